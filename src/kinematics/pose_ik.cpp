// Analytical pose IK of the NAO arm (up to 8 closed-form solutions).
#include "naograsp/kinematics/inverse.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>

#include "ik_common.hpp"
#include "naograsp/kinematics/forward.hpp"

namespace naograsp::kinematics {

using namespace ik;

int PoseIkResult::validCount() const {
  int n = 0;
  for (int i = 0; i < count; ++i) n += solutions[i].within_limits ? 1 : 0;
  return n;
}

PoseIkResult solvePoseIk(const ArmModel& model, const Pose& T_torso_hand, const PoseIkOptions& options) {
  PoseIkResult res;
  const Mat3 R = T_torso_hand.linear();
  const Vec3 p = T_torso_hand.translation();
  if (!R.allFinite() || !p.allFinite()) {
    res.status = Status::kInvalidInput;
    res.message = "target pose is not finite";
    return res;
  }
  const int n = model.dof();
  const Vec3 S = model.shoulderPosition();
  const Vec3 e = model.elbowOffset();
  const double L = model.dimensions().lower_arm_length_m;
  // Wrist and elbow centres follow from the hand frame: the hand offset is fixed in the wrist frame (which
  // has the hand's orientation) and the forearm runs along the hand's x axis.
  const Vec3 W = p - R * model.handOffsetFromWrist();
  const Vec3 E = W - L * R.col(0);
  const Vec3 d = E - S;
  const double upper = e.norm();
  if (std::abs(d.norm() - upper) > options.position_tolerance_m) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "hand pose out of reach: its elbow would be %.4f m from the shoulder (upper arm is %.4f m)",
                  d.norm(), upper);
    res.status = Status::kUnreachable;
    res.message = buf;
    return res;
  }
  double q1[2], q2[2];
  const int ns = solveShoulder(e, d, q1, q2);
  bool any_singular_shoulder = ns == 0;
  ArmData data(model);
  int reaching_rejected = 0;
  double best_rejected_err = 1e300;
  for (int k = 0; k < ns; ++k) {
    const Mat3 M = (rotY(q1[k]) * rotZ(q2[k])).transpose() * R;  // = Rx(q3) Rz(q4) [Rx(q5)]
    JointVector cands[2];
    bool sing[2] = {false, false};
    int nc = 0;
    if (n == 4) {
      JointVector q(4);
      q << q1[k], q2[k], std::atan2(-M(1, 2), M(2, 2)), std::atan2(-M(0, 1), M(0, 0));
      sing[0] = std::abs(std::sin(q[3])) < 1e-7;  // stretched arm: position Jacobian loses rank
      cands[nc++] = q;
    } else {
      const double c4 = std::clamp(M(0, 0), -1.0, 1.0);
      const double s4abs = std::sqrt(std::max(0.0, 1.0 - c4 * c4));
      if (s4abs < 1e-9) {
        // Wrist yaw and elbow yaw share an axis: choose wrist yaw 0 (only their sum is defined).
        JointVector q(5);
        q << q1[k], q2[k], std::atan2(-M(1, 2), M(2, 2)), std::atan2(-M(0, 1), M(0, 0)), 0.0;
        sing[0] = true;
        cands[nc++] = q;
      } else {
        for (double s4 : {s4abs, -s4abs}) {
          JointVector q(5);
          q << q1[k], q2[k], std::atan2(M(2, 0) / s4, M(1, 0) / s4), std::atan2(s4, c4),
              std::atan2(M(0, 2) / s4, -M(0, 1) / s4);
          sing[nc] = s4abs < 1e-7;
          cands[nc++] = q;
        }
      }
    }
    for (int c = 0; c < nc; ++c) {
      JointVector& q = cands[c];
      for (int i = 0; i < n; ++i) q[i] = wrapPi(q[i]);
      forwardKinematics(model, q, data);
      const Pose& H = data.T_torso_link[static_cast<int>(ArmLink::kHand)];
      IkSolution sol;
      sol.q = q;
      sol.position_error_m = (H.translation() - p).norm();
      sol.rotation_error_rad = rotationDistance(H.linear(), R);
      sol.singular = sing[c];
      sol.within_limits = model.withinLimits(q, 1e-9);
      if (sol.position_error_m > options.position_tolerance_m || sol.rotation_error_rad > options.rotation_tolerance_rad) {
        ++reaching_rejected;
        best_rejected_err = std::min(best_rejected_err, sol.rotation_error_rad);
        continue;
      }
      if (res.count < static_cast<int>(res.solutions.size())) res.solutions[res.count++] = sol;
    }
  }
  // Within-limit solutions first, keeping the branch order otherwise.
  std::stable_partition(res.solutions.begin(), res.solutions.begin() + res.count,
                        [](const IkSolution& s) { return s.within_limits; });
  if (res.count == 0) {
    res.status = any_singular_shoulder ? Status::kSingular : Status::kUnreachable;
    if (any_singular_shoulder) {
      res.message = "shoulder singularity: the upper arm lies on the shoulder pitch axis";
    } else {
      char buf[200];
      std::snprintf(buf, sizeof buf, "orientation not attainable by the %d-DOF arm (closest candidate off by %.3g rad)",
                    n, reaching_rejected ? best_rejected_err : 0.0);
      res.message = buf;
    }
    return res;
  }
  if (res.validCount() > 0) {
    res.status = Status::kOk;
    return res;
  }
  bool all_singular = true;
  for (int i = 0; i < res.count; ++i) all_singular = all_singular && res.solutions[i].singular;
  res.status = all_singular ? Status::kSingular : Status::kUnreachable;
  res.message = std::string(all_singular ? "singular pose (stretched arm); " : "") + std::to_string(res.count) +
                " solution(s) reach the pose but violate joint limits: " + describeLimit(model, res.solutions[0].q);
  return res;
}

}  // namespace naograsp::kinematics
