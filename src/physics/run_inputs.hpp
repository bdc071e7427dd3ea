#pragma once
/// \file Internal to the physics module: a written grasp run read back (trajectory.json's sent motion,
/// report.json's scene, config.yaml's arm and body, scene.ply's obstacle voxels). Every malformed input throws
/// IoError/ConfigError naming the file and the field.

#include <string>
#include <vector>

#include "mjcf.hpp"

namespace naograsp::physics::detail {

/// One commanded joint's sent motion: the angleInterpolationBezier keys of trajectory.json.
struct BezierTrack {
  std::string name;
  std::vector<double> times_s, values;
  std::vector<double> before_dt, before_dv, after_dt, after_dv;  ///< The two handles of each key.
  bool from_start = false;  ///< An arm joint: moves from start_value at time 0 (at rest) to its first key.
  double start_value = 0.0;
  /// Value and its time derivative at t (before the first key: the start or the first value; after the
  /// last: the last value, at rest).
  void at(double t, double& q, double& dq) const;
};

/// Everything the rehearsal needs from the run directory.
struct RunInputs {
  std::string dir;
  std::vector<BezierTrack> tracks;  ///< Arm joints (4), wrist yaw, hand: the model's actuator order.
  double duration_s = 0.0;
  double t_p0 = 0, t_p1 = 0, t_p2 = 0, t_p2_closed = 0, t_p3 = 0, t_p4 = 0, t_p4_open = 0;
  std::string grasp_mode;
  double payload_kg = 0.05;
  SceneSpec scene;                  ///< Table, body, obstacles and the object (no payload at the hand).
};

/// Reads `dir`/trajectory.json, report.json, config.yaml (and the files it names) and scene.ply.
RunInputs readRunInputs(const std::string& dir);

}  // namespace naograsp::physics::detail
