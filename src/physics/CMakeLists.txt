# The physics rehearsal of a grasp run on MuJoCo (issue #26): the MJCF made from the project's own arm, hand
# and scene model, the replay of trajectory.json, the two tiers' verdicts and rehearsal.png. MuJoCo's headers
# stay inside src/physics/*.cpp; without MuJoCo (NAOGRASP_HAVE_MUJOCO=0) the functions say it is not built.
naograsp_module(NAME physics
  PUBLIC_DEPS naograsp_core naograsp_kinematics naograsp_mapping naograsp_grasp
  PRIVATE_DEPS naograsp_perception naograsp_mujoco_deps opencv_core opencv_imgproc nlohmann_json::nlohmann_json)
