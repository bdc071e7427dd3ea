# simulator scene whose camera position holds a NaN
name: nan_scene
camera: {T_torso_camera: {position_m: [.nan, 0, 0.5], look_at_m: [0.2, 0, 0]}}
