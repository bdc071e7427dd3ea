# Grasp scene with an obstacle: grasp_clear plus a low grey block (4 x 3 x 2.5 cm) between the can and the
# place point (grasp/grasp.yaml's place_m), under the straight carry from the lift p3 down to the place p4, so
# the run carries the can over it. (A taller block there, or one nearer the can, leaves no room for the open
# hand: its thumb reaches about 5 cm across the closing axis.)
# Torso frame (x forward, y left, z up), metres. Table top at z = -0.02. Canonical camera pose.
name: grasp_obstacle
camera:
  T_torso_camera: {position_m: [0.80, -0.10, 0.40], look_at_m: [0.17, -0.10, -0.02]}
table: {name: table, center_m: [0.215, -0.05, -0.045], size_m: [0.27, 0.50, 0.05], rgb: [205, 200, 190]}
objects:
  - {name: red_can, shape: cylinder, center_m: [0.23, -0.12, 0.025], radius_m: 0.0175, height_m: 0.09, rgb: [200, 30, 30], target: true}
obstacles:
  - {name: block, shape: box, center_m: [0.19, -0.08, -0.0075], size_m: [0.04, 0.03, 0.025], rgb: [95, 100, 115]}
