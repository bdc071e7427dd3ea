# Obstacle scene: the clear scene plus a tall grey box between the hand's rest area (near the torso) and
# the target. Torso frame, metres. Table top at z = -0.02.
name: obstacle
camera:
  T_torso_camera: {position_m: [0.80, -0.10, 0.40], look_at_m: [0.17, -0.10, -0.02]}
table: {name: table, center_m: [0.215, -0.05, -0.045], size_m: [0.27, 0.50, 0.05], rgb: [205, 200, 190]}
objects:
  - {name: red_box, shape: box, center_m: [0.17, -0.10, 0.0025], size_m: [0.045, 0.045, 0.045], rgb: [200, 30, 30], target: true}
obstacles:
  - {name: wall_box, shape: box, center_m: [0.11, -0.10, 0.04], size_m: [0.035, 0.08, 0.12], rgb: [95, 100, 115]}
