# OctoMap and FCL stay inside src/mapping/*.cpp (their imported targets here are `octomap` and `fcl`).
naograsp_module(NAME mapping
  PUBLIC_DEPS naograsp_core naograsp_kinematics
  PRIVATE_DEPS octomap fcl)
