#include "naograsp/grasp/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include <nlohmann/json.hpp>

#include "naograsp/core/parallel.hpp"
#include "naograsp/core/sampling.hpp"
#include "naograsp/core/validate.hpp"

namespace naograsp::grasp {

double appendTimed(JointTrajectory& traj, const kinematics::ArmModel& arm, const JointVector& from, double t0,
                   const std::vector<JointVector>& path, double fraction, double min_dt_s,
                   const std::string& last_label) {
  const JointVector& vmax = arm.velocityLimits();
  JointVector prev = from;
  double t = t0;
  for (std::size_t i = 0; i < path.size(); ++i) {
    double dt = min_dt_s;
    for (int j = 0; j < arm.dof(); ++j) dt = std::max(dt, std::abs(path[i][j] - prev[j]) / (fraction * vmax[j]));
    t += dt;
    traj.times_s.push_back(t);
    traj.joints.push_back(path[i]);
    traj.labels.push_back(i + 1 == path.size() ? last_label : "");
    prev = path[i];
  }
  return t;
}

std::vector<JointVector> sentTangents(const JointTrajectory& traj, const JointVector& start) {
  const std::size_t n = traj.size();
  const Eigen::Index dof = start.size();
  std::vector<JointVector> m(n + 1, JointVector::Zero(dof));
  auto point = [&](std::size_t k) -> const JointVector& { return k == 0 ? start : traj.joints[k - 1]; };
  auto time = [&](std::size_t k) { return k == 0 ? 0.0 : traj.times_s[k - 1]; };
  for (std::size_t k = 1; k + 1 <= n; ++k) {  // interior points 1 .. n-1 (0 and n keep a zero tangent)
    const double h0 = time(k) - time(k - 1), h1 = time(k + 1) - time(k);
    if (!(h0 > 0) || !(h1 > 0)) continue;
    for (Eigen::Index j = 0; j < dof; ++j) {
      const double d0 = (point(k)[j] - point(k - 1)[j]) / h0, d1 = (point(k + 1)[j] - point(k)[j]) / h1;
      if (!(d0 * d1 > 0)) continue;  // stops or turns here: zero tangent, no overshoot
      const double harmonic = 2.0 * d0 * d1 / (d0 + d1);
      const double cap = 1.5 * std::min(std::abs(d0), std::abs(d1));
      m[k][j] = std::copysign(std::min(std::abs(harmonic), cap), d0);
    }
  }
  return m;
}

void interpolate(const JointTrajectory& traj, const JointVector& start, const std::vector<JointVector>& tangents,
                 double t, JointVector& q, JointVector& dq) {
  const std::size_t n = traj.size();
  if (n == 0 || t <= 0) {
    q = start;
    dq = JointVector::Zero(start.size());
    return;
  }
  // Interval k: from point k-1 (time T_{k-1}) to point k (keyframe k-1).
  std::size_t k = static_cast<std::size_t>(std::lower_bound(traj.times_s.begin(), traj.times_s.end(), t) -
                                           traj.times_s.begin()) + 1;
  if (k > n) {
    q = traj.joints.back();
    dq = JointVector::Zero(start.size());
    return;
  }
  const JointVector& a = k == 1 ? start : traj.joints[k - 2];
  const JointVector& b = traj.joints[k - 1];
  const double t0 = k == 1 ? 0.0 : traj.times_s[k - 2], h = traj.times_s[k - 1] - t0;
  const double u = std::clamp((t - t0) / h, 0.0, 1.0), u2 = u * u, u3 = u2 * u;
  const double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2, h11 = u3 - u2;
  const double d00 = 6 * u2 - 6 * u, d10 = 3 * u2 - 4 * u + 1, d01 = -6 * u2 + 6 * u, d11 = 3 * u2 - 2 * u;
  const JointVector& m0 = tangents[k - 1];
  const JointVector& m1 = tangents[k];
  q = h00 * a + h10 * h * m0 + h01 * b + h11 * h * m1;
  dq = (d00 * a + d01 * b) / h + d10 * m0 + d11 * m1;
}

TrajectoryCheck checkTrajectory(const JointTrajectory& traj, const JointVector& start,
                                const kinematics::ArmModel& arm, const mapping::FclArmChecker& exact,
                                double resolution_rad, const mapping::FclArmChecker* carrying_exact,
                                const mapping::FclArmChecker* near_exact) {
  TrajectoryCheck c;
  auto note = [&](const std::string& what) {
    if (c.first_problem.empty()) c.first_problem = what;
  };
  const auto tangents = sentTangents(traj, start);
  // Every state FCL must decide, gathered first (the straight segment between the keyframes and the sent
  // motion's states, each with its phase's checker), decided on innerThreads() threads, then read in the
  // serial order below: the verdicts, notes and counts are the serial loop's.
  struct Interval {
    bool checkable = false;
    std::size_t straight_begin = 0, sent_begin = 0, end = 0;  // into `states`
  };
  std::vector<Interval> intervals(traj.size());
  std::vector<JointVector> states, rates;
  std::vector<const mapping::FclArmChecker*> checkers;
  states.push_back(start);
  rates.push_back(JointVector());
  checkers.push_back(&exact);
  {
    JointVector prev = start;
    double t_prev = 0.0;
    JointVector qs, dqs;
    for (std::size_t k = 0; k < traj.size(); ++k) {
      const JointVector& q = traj.joints[k];
      const double t = traj.times_s[k];
      const bool carried = carrying_exact && k < traj.carrying.size() && traj.carrying[k];
      const bool near = near_exact && k < traj.near_target.size() && traj.near_target[k];
      const mapping::FclArmChecker* checker = carried ? carrying_exact : (near ? near_exact : &exact);
      const double dt = t - t_prev;
      const double span = (q - prev).cwiseAbs().maxCoeff();
      const auto pieces = edgePieces(span, resolution_rad);
      const auto sent_pieces = edgePieces(1.5 * span, resolution_rad);
      Interval& iv = intervals[k];
      iv.checkable = pieces && sent_pieces && dt > 0;
      iv.straight_begin = states.size();
      if (iv.checkable) {
        const std::int64_t n = *pieces;
        for (std::int64_t i = 1; i <= n; ++i) {
          states.push_back(prev + (q - prev) * (static_cast<double>(i) / n));
          rates.push_back(JointVector());
          checkers.push_back(checker);
        }
        iv.sent_begin = states.size();
        for (std::int64_t i = 1; i <= *sent_pieces; ++i) {
          interpolate(traj, start, tangents, t_prev + dt * (static_cast<double>(i) / *sent_pieces), qs, dqs);
          states.push_back(qs);
          rates.push_back(dqs);
          checkers.push_back(checker);
        }
      } else {
        iv.sent_begin = states.size();
      }
      iv.end = states.size();
      prev = q;
      t_prev = t;
    }
  }
  std::vector<mapping::CollisionKind> kinds(states.size(), mapping::CollisionKind::kNone);
  parallelFor(states.size(), [&](std::size_t i) { kinds[i] = checkers[i]->check(states[i]); }, 64);

  JointVector prev = start;
  double t_prev = 0.0;
  if (kinds[0] != mapping::CollisionKind::kNone) {
    c.collision_free = false;
    note("start state in collision");
  }
  ++c.exact_checks;
  for (std::size_t k = 0; k < traj.size(); ++k) {
    const JointVector& q = traj.joints[k];
    const double t = traj.times_s[k];
    const bool carried = carrying_exact && k < traj.carrying.size() && traj.carrying[k];
    const std::string at = "keyframe " + std::to_string(k) + " (t = " + fmtNumber(t) + " s)";
    if (!arm.withinLimits(q, 1e-9)) {
      c.within_limits = false;
      note(at + ": outside joint limits");
    }
    const double dt = t - t_prev;
    if (!(dt > 0)) {
      c.within_velocity = false;
      note(at + ": time does not increase");
    } else {
      for (int j = 0; j < arm.dof(); ++j) {
        const double ratio = std::abs(q[j] - prev[j]) / dt / arm.velocityLimits()[j];
        c.max_velocity_ratio = std::max(c.max_velocity_ratio, ratio);
        if (ratio > 1.0 + 1e-9) {
          c.within_velocity = false;
          note(at + ": " + arm.jointNames()[j] + " exceeds its velocity limit");
        }
      }
    }
    // Exact checks along the straight joint-space segment between the keyframes. The sent motion moves each
    // joint at most 1.5 x its straight rate: 1.5 x the pieces keep its steps within the resolution too.
    const Interval& iv = intervals[k];
    if (!iv.checkable) {
      // Never a pass with fewer checks than the resolution asks for.
      c.collision_free = false;
      note(at + ": the interval cannot be checked at resolution " + fmtNumber(resolution_rad) + " rad");
      prev = q;
      t_prev = t;
      continue;
    }
    const std::size_t n = iv.sent_begin - iv.straight_begin;
    c.max_check_spacing_rad = std::max(c.max_check_spacing_rad, (q - prev).cwiseAbs().maxCoeff() / static_cast<double>(n));
    for (std::size_t i = iv.straight_begin; i < iv.sent_begin; ++i) {
      ++c.exact_checks;
      if (kinds[i] != mapping::CollisionKind::kNone) {
        c.collision_free = false;
        note(at + ": arm" + (carried ? " with the held object" : "") + " in collision (" +
             std::string(mapping::toString(kinds[i])) + ") on the way to it");
        break;
      }
    }
    // The sent motion: its states (limits, collisions) and velocities.
    JointVector q_last = prev;
    for (std::size_t i = iv.sent_begin; i < iv.end; ++i) {
      const JointVector& qs = states[i];
      const JointVector& dqs = rates[i];
      for (int j = 0; j < arm.dof(); ++j)
        c.max_sent_velocity_ratio = std::max(c.max_sent_velocity_ratio, std::abs(dqs[j]) / arm.velocityLimits()[j]);
      c.max_check_spacing_rad = std::max(c.max_check_spacing_rad, (qs - q_last).cwiseAbs().maxCoeff());
      q_last = qs;
      if (!arm.withinLimits(qs, 1e-9)) {
        c.within_limits = false;
        note(at + ": the sent motion leaves the joint limits on the way to it");
      }
      ++c.exact_checks;
      if (kinds[i] != mapping::CollisionKind::kNone) {
        c.collision_free = false;
        note(at + ": the sent motion is in collision (" + std::string(mapping::toString(kinds[i])) + ") on the way to it");
        break;
      }
    }
    prev = q;
    t_prev = t;
  }
  c.sent_motion_checked = true;
  if (c.max_sent_velocity_ratio > 1.0 + 1e-9) {
    c.within_velocity = false;
    note("the sent motion exceeds a velocity limit (" + fmtNumber(c.max_sent_velocity_ratio) + " x)");
  }
  if (!traj.hand_keys.empty()) {
    double tp = 0.0;
    for (const auto& h : traj.hand_keys) {
      if (!(h.time_s > tp) || !(h.value >= 0.0 && h.value <= 1.0)) {
        c.within_limits = false;
        note(traj.hand_name + " keyframe at t = " + fmtNumber(h.time_s) + " s: times must increase, values in [0, 1]");
      }
      tp = h.time_s;
    }
  }
  return c;
}

std::vector<JointTrack> jointTracks(const JointTrajectory& traj, const JointVector& start) {
  std::vector<JointTrack> out;
  const auto m = sentTangents(traj, start);
  for (std::size_t jn = 0; jn < traj.joint_names.size(); ++jn) {
    const auto j = static_cast<Eigen::Index>(jn);
    JointTrack t{traj.joint_names[jn], {}, {}, {}, true, start[j]};
    for (std::size_t k = 0; k < traj.size(); ++k) {
      t.times_s.push_back(traj.times_s[k]);
      t.values.push_back(traj.joints[k][j]);
      t.tangents.push_back(m[k + 1][j]);
    }
    out.push_back(std::move(t));
  }
  if (!traj.wrist_name.empty()) {
    JointTrack w{traj.wrist_name, {traj.wrist_first_s}, {traj.wrist_yaw_rad}, {0.0}, false, traj.wrist_yaw_rad};
    if (traj.duration() > traj.wrist_first_s) {
      w.times_s.push_back(traj.duration());
      w.values.push_back(traj.wrist_yaw_rad);
      w.tangents.push_back(0.0);
    }
    out.push_back(std::move(w));
  }
  if (!traj.hand_name.empty() && !traj.hand_keys.empty()) {
    JointTrack h{traj.hand_name, {}, {}, {}, false, traj.hand_keys.front().value};
    for (const auto& k : traj.hand_keys) {
      h.times_s.push_back(k.time_s);
      h.values.push_back(k.value);
      h.tangents.push_back(0.0);
    }
    out.push_back(std::move(h));
  }
  return out;
}

namespace {

/// Linear interpolation of a track at t (its first value before its first key).
double valueAt(const JointTrack& tr, double t) {
  if (tr.times_s.empty()) return 0.0;
  if (t <= tr.times_s.front()) return tr.values.front();
  for (std::size_t i = 1; i < tr.times_s.size(); ++i)
    if (t <= tr.times_s[i]) {
      const double f = (t - tr.times_s[i - 1]) / (tr.times_s[i] - tr.times_s[i - 1]);
      return tr.values[i - 1] + f * (tr.values[i] - tr.values[i - 1]);
    }
  return tr.values.back();
}

}  // namespace

std::string trajectoryToJson(const JointTrajectory& traj, const JointVector& start) {
  nlohmann::json j;
  const auto all = jointTracks(traj, start);
  nlohmann::json names = nlohmann::json::array(), angles = nlohmann::json::array(), times = nlohmann::json::array();
  nlohmann::json bezier = nlohmann::json::array();
  for (const auto& tr : all) {
    names.push_back(tr.name);
    angles.push_back(tr.values);
    times.push_back(tr.times_s);
    // angleInterpolationBezier keys: [angle, [3, dt_left, dangle_left], [3, dt_right, dangle_right]]
    // (type 3 = Bezier), handles a third of the interval away along the tangent: exactly the cubic Hermite
    // that checkTrajectory checked.
    nlohmann::json keys = nlohmann::json::array();
    for (std::size_t i = 0; i < tr.times_s.size(); ++i) {
      const double h_left = tr.times_s[i] - (i == 0 ? 0.0 : tr.times_s[i - 1]);
      const double h_right = i + 1 < tr.times_s.size() ? tr.times_s[i + 1] - tr.times_s[i] : 0.0;
      keys.push_back({tr.values[i], {3, -h_left / 3.0, -tr.tangents[i] * h_left / 3.0},
                      {3, h_right / 3.0, tr.tangents[i] * h_right / 3.0}});
    }
    bezier.push_back(keys);
  }
  j["names"] = names;
  j["angleLists"] = angles;
  j["timeLists"] = times;
  j["isAbsolute"] = true;
  j["bezier"] = {{"names", names}, {"times", times}, {"controlPoints", bezier},
                 {"note", "ALMotion.angleInterpolationBezier(names, times, controlPoints) executes exactly the "
                          "checked motion"}};
  nlohmann::json s = nlohmann::json::array();
  for (Eigen::Index i = 0; i < start.size(); ++i) s.push_back(start[i]);
  j["start_joints_rad"] = s;
  nlohmann::json hand = nlohmann::json::array();
  for (const auto& e : traj.hand_events) hand.push_back({{"time_s", e.time_s}, {"action", e.action}, {"at", e.label}});
  j["hand"] = hand;
  nlohmann::json labels = nlohmann::json::array();
  for (std::size_t k = 0; k < traj.size(); ++k)
    if (!traj.labels[k].empty()) labels.push_back({{"label", traj.labels[k]}, {"keyframe", k}, {"time_s", traj.times_s[k]}});
  j["waypoints"] = labels;
  j["duration_s"] = std::max(traj.duration(), traj.hand_keys.empty() ? 0.0 : traj.hand_keys.back().time_s);
  return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

std::string trajectoryToCsv(const JointTrajectory& traj, const JointVector& start) {
  const auto all = jointTracks(traj, start);
  std::vector<double> times{0.0};
  for (const auto& tr : all) times.insert(times.end(), tr.times_s.begin(), tr.times_s.end());
  std::sort(times.begin(), times.end());
  times.erase(std::unique(times.begin(), times.end()), times.end());
  std::ostringstream s;
  s << std::setprecision(10) << "time_s";
  for (const auto& tr : all) s << "," << tr.name;
  s << "\n";
  for (const double t : times) {
    s << t;
    for (std::size_t i = 0; i < all.size(); ++i) {
      // Arm joints start at `start`; the wrist and hand at their first commanded value.
      double v;
      if (i < traj.joint_names.size() && t <= all[i].times_s.front()) {
        const double t1 = all[i].times_s.front();
        v = start[static_cast<Eigen::Index>(i)] + (t / t1) * (all[i].values.front() - start[static_cast<Eigen::Index>(i)]);
      } else {
        v = valueAt(all[i], t);
      }
      s << "," << v;
    }
    s << "\n";
  }
  return s.str();
}

}  // namespace naograsp::grasp
