# The composition layer: every workflow that joins modules (the grasp run as named stages, capture-set
# calibration, the map from captures, the scenario checkers). Depends on every module below it.
naograsp_module(NAME workflow
  PUBLIC_DEPS naograsp_core naograsp_kinematics naograsp_calibration naograsp_perception naograsp_planning
              naograsp_mapping naograsp_grasp)
