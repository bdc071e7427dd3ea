naograsp_module(NAME grasp PUBLIC_DEPS naograsp_core naograsp_kinematics naograsp_calibration naograsp_perception
                                       naograsp_planning naograsp_mapping
                       PRIVATE_DEPS nlohmann_json::nlohmann_json)
