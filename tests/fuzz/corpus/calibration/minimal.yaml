T_torso_camera: {scale: 1.0, translation_m: [0.8, -0.1, 0.4], rotation_rpy_rad: [-2.16, 0, 1.57]}
