# Calibration capture 3 (scripts/make-calib-set.sh): the marker at FK(joints.csv line) + offset.
name: capture_03
camera:
  T_torso_camera: {position_m: [0.80, -0.10, 0.40], look_at_m: [0.17, -0.10, -0.02]}
# Out of view, behind the Kinect (the scene format needs a table): the capture shows the marker alone.
table: {name: table, center_m: [1.60, -0.10, -0.30], size_m: [0.20, 0.20, 0.05], rgb: [205, 200, 190]}
objects:
  - {name: marker, shape: sphere, center_m: [0.096823377, 0.008192224, -0.015070690], radius_m: 0.020, rgb: [40, 190, 70], target: true}
