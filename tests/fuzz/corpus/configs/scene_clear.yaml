# Clear scene: a small red box on the table in front of the NAO's right hand, nothing in the way.
# Torso frame (x forward, y left, z up), metres. Table top at z = -0.02.
name: clear
camera:
  T_torso_camera: {position_m: [0.80, -0.10, 0.40], look_at_m: [0.17, -0.10, -0.02]}
table: {name: table, center_m: [0.215, -0.05, -0.045], size_m: [0.27, 0.50, 0.05], rgb: [205, 200, 190]}
objects:
  - {name: red_box, shape: box, center_m: [0.17, -0.10, 0.0025], size_m: [0.045, 0.045, 0.045], rgb: [200, 30, 30], target: true}
