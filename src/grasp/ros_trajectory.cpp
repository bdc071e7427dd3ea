#include "naograsp/grasp/ros_trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "naograsp/core/number_format.hpp"

namespace naograsp::grasp {

void sampleTrack(const JointTrack& track, double t_s, double& position, double& velocity) {
  const auto& T = track.times_s;
  velocity = 0.0;
  if (T.empty()) {
    position = track.start_value;
    return;
  }
  if (t_s >= T.back()) {
    position = track.values.back();
    return;
  }
  // The piece [t0, t1] holding t_s: before the first key, from time 0 (an arm joint moves from its start
  // value at rest; the others hold their first value).
  const std::size_t i = static_cast<std::size_t>(std::upper_bound(T.begin(), T.end(), t_s) - T.begin());
  if (i == 0 && !track.from_start) {
    position = track.values.front();
    return;
  }
  const double t0 = i == 0 ? 0.0 : T[i - 1], t1 = T[i], h = t1 - t0;
  const double p0 = i == 0 ? track.start_value : track.values[i - 1], p1 = track.values[i];
  const double m0 = i == 0 ? 0.0 : track.tangents[i - 1], m1 = track.tangents[i];
  const double u = std::clamp((t_s - t0) / h, 0.0, 1.0), u2 = u * u, u3 = u2 * u;
  position = (2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * h * m0 + (-2 * u3 + 3 * u2) * p1 + (u3 - u2) * h * m1;
  velocity = ((6 * u2 - 6 * u) * (p0 - p1)) / h + (3 * u2 - 4 * u + 1) * m0 + (3 * u2 - 2 * u) * m1;
}

RosJointTrajectory toRosJointTrajectory(const JointTrajectory& traj, const JointVector& start,
                                        const std::string& frame_id) {
  RosJointTrajectory out;
  out.frame_id = frame_id;
  const auto tracks = jointTracks(traj, start);
  std::vector<double> times;
  for (const auto& tr : tracks) {
    out.joint_names.push_back(tr.name);
    times.insert(times.end(), tr.times_s.begin(), tr.times_s.end());
  }
  std::sort(times.begin(), times.end());
  std::int64_t last_ns = 0;
  for (const double t : times) {
    const auto ns = static_cast<std::int64_t>(std::llround(t * 1e9));
    if (ns <= last_ns) continue;  // the same time point (or, for a malformed input, not after the last)
    last_ns = ns;
    RosTrajectoryPoint p;
    p.time_from_start_ns = ns;
    p.positions.resize(tracks.size());
    p.velocities.resize(tracks.size());
    // At the key time itself (not the rounded one): each joint's key value exactly.
    for (std::size_t j = 0; j < tracks.size(); ++j) sampleTrack(tracks[j], t, p.positions[j], p.velocities[j]);
    out.points.push_back(std::move(p));
  }
  return out;
}

namespace {

std::string list(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + shortestNumber(v[i]);
  return s + "]";
}

/// A YAML double-quoted scalar (names are plain ASCII here, but never trust that in a file format).
std::string quoted(const std::string& text) {
  std::string s = "\"";
  for (const char c : text) {
    if (c == '"' || c == '\\') s += '\\';
    if (static_cast<unsigned char>(c) < 0x20) continue;
    s += c;
  }
  return s + "\"";
}

}  // namespace

std::string rosJointTrajectoryYaml(const RosJointTrajectory& traj, const std::vector<std::string>& comment) {
  std::ostringstream s;
  for (const auto& line : comment) s << "# " << line << "\n";
  s << "header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: " << quoted(traj.frame_id) << "\n";
  s << "joint_names:\n";
  for (const auto& n : traj.joint_names) s << "- " << quoted(n) << "\n";
  s << "points:\n";
  for (const auto& p : traj.points) {
    s << "- positions: " << list(p.positions) << "\n  velocities: " << list(p.velocities)
      << "\n  accelerations: []\n  effort: []\n  time_from_start:\n    sec: " << p.time_from_start_ns / 1000000000
      << "\n    nanosec: " << p.time_from_start_ns % 1000000000 << "\n";
  }
  return s.str();
}

}  // namespace naograsp::grasp
