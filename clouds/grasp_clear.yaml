# Grasp scene without an obstacle: a red can (3.5 cm across, 9 cm tall) on the table in front of the NAO's
# right hand, 23 cm ahead and 12 cm to the right: NAO's hand (nao_V50.urdf) closes round a cylinder up to
# about 4 cm across with its open digits clear of it, and the 4-joint arm brings its forearm in line with a
# side grasp of it from behind there (nearer the body no approach meets a grasp of it). The grasp run's
# default start pose (grasp/grasp.yaml) puts the hand out to the right at about (0.138, -0.216, 0.037).
# Torso frame (x forward, y left, z up), metres. Table top at z = -0.02. Canonical camera pose.
name: grasp_clear
camera:
  T_torso_camera: {position_m: [0.80, -0.10, 0.40], look_at_m: [0.17, -0.10, -0.02]}
table: {name: table, center_m: [0.215, -0.05, -0.045], size_m: [0.27, 0.50, 0.05], rgb: [205, 200, 190]}
objects:
  - {name: red_can, shape: cylinder, center_m: [0.23, -0.12, 0.025], radius_m: 0.0175, height_m: 0.09, rgb: [200, 30, 30], target: true}
