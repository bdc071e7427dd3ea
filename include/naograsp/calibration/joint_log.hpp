#pragma once
/// \file The joint log of a calibration capture set: one row per capture, naming the capture file and the
/// arm's joint angles when it was taken. Format (CSV, header required, '#' comments and blank lines allowed):
/// \code
///   capture,shoulder_pitch_deg,shoulder_roll_deg,elbow_yaw_deg,elbow_roll_deg[,wrist_yaw_deg]
///   capture_01.pcd,10.5,-20,45,60
/// \endcode
/// Every joint column carries its unit as a suffix, `_deg` or `_rad` (columns may mix units); the joints come
/// in NAOqi's order (ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll, and optionally WristYaw for the 5-DOF
/// arm). `capture` is a plain file name (no directory part, no comma, unique), relative to the capture folder.
/// The calibration module knows nothing of the arm model: joint limits are checked by the caller.

#include <string>
#include <string_view>
#include <vector>

#include "naograsp/core/types.hpp"

namespace naograsp::calibration {

/// One row of a joint log.
struct JointLogEntry {
  std::string capture;      ///< Capture file name (relative to the capture folder).
  JointVector joints_rad;   ///< Joint angles (rad), JointLog::joint_names order.
  int line = 0;             ///< 1-based line in the source.
};

/// A parsed joint log.
struct JointLog {
  std::string source;                    ///< File name (for messages).
  std::vector<std::string> joint_names;  ///< Without unit suffix: shoulder_pitch, ..., [wrist_yaw].
  std::vector<bool> degrees;             ///< Per joint column: the file gave degrees (else radians).
  std::vector<JointLogEntry> entries;    ///< In file order; at least one.

  /// Number of joints per row (4 or 5).
  int dof() const { return static_cast<int>(joint_names.size()); }
};

/// Parses a joint log from text; `source_name` names it in messages. Pure (no file access). Throws
/// ConfigError "source:line:col: reason" (col is the 1-based column) for a missing or wrong header, a wrong
/// column count, a non-numeric or non-finite angle, an empty, duplicate or path-like capture name, or a file
/// with no data rows.
JointLog parseJointLog(std::string_view text, const std::string& source_name);

/// Reads and parses `path`. Throws IoError if unreadable, ConfigError as parseJointLog.
JointLog readJointLog(const std::string& path);

}  // namespace naograsp::calibration
