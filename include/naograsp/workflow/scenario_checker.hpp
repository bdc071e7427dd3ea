#pragma once
/// \file The validity checker for a planning scenario: point robots use the scenario's exact obstacle
/// checker; robot scenarios (`robot: nao_right_arm`) use the arm collision model the grasp run uses
/// (mapping::ArmStateChecker: capsules on the FK link frames, fast sphere cover then FCL), with the
/// scenario's torso, boxes and spheres as the body and static obstacles, its link_radius_m for every arm
/// part and its check_resolution as the motion resolution, restricted to the scenario's bounds.

#include <memory>

#include "naograsp/mapping/arm_collision.hpp"
#include "naograsp/planning/scenario.hpp"

namespace naograsp::workflow {

/// The arm collision model of a robot scenario. Throws ConfigError naming the scenario file for a robot
/// other than nao_right_arm, bounds beyond the joint limits or a check_resolution outside [0.001, 0.2] rad.
mapping::ArmCollisionConfig scenarioArmConfig(const planning::Scenario& scenario);

/// The checker for `scenario` (see the file comment). Throws ConfigError as scenarioArmConfig.
std::unique_ptr<StateChecker> makeScenarioChecker(const planning::Scenario& scenario);

}  // namespace naograsp::workflow
