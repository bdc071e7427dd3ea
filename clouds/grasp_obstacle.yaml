# Grasp scene with an obstacle: grasp_clear plus a grey block (4 x 3 x 6.5 cm) standing across the straight
# hand path from the start pose to the pre-grasp point (the hand above the can, fingers down to straddle it
# for the side grasp from behind), so the run must detour over it (going round either end leaves the arm's
# reachable shell; a block much taller leaves no room for the forearm at the pre-grasp).
# Torso frame (x forward, y left, z up), metres. Table top at z = -0.02. Canonical camera pose.
name: grasp_obstacle
camera:
  T_torso_camera: {position_m: [0.80, -0.10, 0.40], look_at_m: [0.17, -0.10, -0.02]}
table: {name: table, center_m: [0.215, -0.05, -0.045], size_m: [0.27, 0.50, 0.05], rgb: [205, 200, 190]}
objects:
  - {name: red_can, shape: cylinder, center_m: [0.22, -0.08, 0.025], radius_m: 0.0225, height_m: 0.09, rgb: [200, 30, 30], target: true}
obstacles:
  - {name: block, shape: box, center_m: [0.155, -0.16, 0.0125], size_m: [0.04, 0.03, 0.065], rgb: [95, 100, 115]}
