# Cluttered scene: a red cylinder (the target) among differently coloured objects and an obstacle.
# Torso frame, metres. Table top at z = -0.02.
name: cluttered
camera:
  T_torso_camera: {position_m: [0.80, -0.10, 0.40], look_at_m: [0.17, -0.10, -0.02]}
table: {name: table, center_m: [0.215, -0.05, -0.045], size_m: [0.27, 0.50, 0.05], rgb: [205, 200, 190]}
objects:
  - {name: red_cylinder, shape: cylinder, center_m: [0.17, -0.10, 0.005], radius_m: 0.0225, height_m: 0.05, rgb: [190, 25, 35], target: true}
  - {name: green_box, shape: box, center_m: [0.24, 0.03, 0.015], size_m: [0.04, 0.06, 0.07], rpy_rad: [0, 0, 0.5], rgb: [40, 160, 60]}
  - {name: yellow_ball, shape: sphere, center_m: [0.26, -0.21, 0.005], radius_m: 0.025, rgb: [220, 200, 40]}
  - {name: blue_can, shape: cylinder, center_m: [0.13, 0.05, 0.025], radius_m: 0.02, height_m: 0.09, rgb: [40, 70, 190]}
obstacles:
  - {name: wall_box, shape: box, center_m: [0.11, -0.17, 0.04], size_m: [0.035, 0.08, 0.12], rgb: [95, 100, 115]}
