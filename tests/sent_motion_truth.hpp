#pragma once
// Independent measures of a grasp run's sent motion against true solids (the simulator's scene), shared by
// the tests that check what the robot would do: FK of the sent (interpolated) joints, the arm's axis as
// segments, distances to an axis-aligned box. Nothing here comes from the collision model the planner used.

#include <algorithm>

#include "naograsp/grasp/grasp_candidates.hpp"
#include "naograsp/grasp/hand_model.hpp"
#include "naograsp/grasp/trajectory.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/mapping/geometry.hpp"
#include "naograsp/workflow/grasp_run.hpp"

namespace naograsp::test {

/// Signed distance from `p` to the axis-aligned `box` (negative inside: minus the depth to the nearest face).
inline double signedBoxDistance(const Vec3& p, const mapping::Box& box) {
  const Vec3 local = (p - box.T_torso_box.translation()).cwiseAbs() - box.half_extents;
  const double out = local.cwiseMax(0.0).norm();
  return out > 0 ? out : local.maxCoeff();
}

/// Smallest signed distance from the arm's axis parts [first, last] (0 shoulder-elbow, 1 elbow-wrist, 2 wrist
/// to hand point, 3 hand point to the open fingertips 54 mm ahead) to `box` along the sent motion in [t0, t1],
/// sampled every 2 ms.
inline double sentAxisClearance(const workflow::GraspRun& run, const kinematics::ArmModel& arm,
                                const mapping::Box& box, double t0, double t1, int first = 0, int last = 2) {
  const auto tangents = grasp::sentTangents(run.trajectory, run.start_joints);
  kinematics::ArmData data(arm);
  double d = 1e9;
  JointVector q, dq;
  for (double t = std::max(0.0, t0); t <= std::min(t1, run.trajectory.duration()); t += 0.002) {
    grasp::interpolate(run.trajectory, run.start_joints, tangents, t, q, dq);
    kinematics::forwardKinematics(arm, q, data);
    const Pose& H = data.T_torso_link[3];
    const Vec3 pts[5] = {arm.shoulderPosition(), data.T_torso_link[1].translation(), data.T_torso_link[2].translation(),
                         H.translation(), H * Vec3(0.054, 0, 0)};
    for (int k = first; k <= last; ++k)
      for (int i = 0; i <= 20; ++i) d = std::min(d, signedBoxDistance(pts[k] + (pts[k + 1] - pts[k]) * (i / 20.0), box));
  }
  return d;
}

/// Smallest signed distance from the OPEN hand's solids (grasp::HandModel's digits and palm, from the URDF)
/// to the true object `truth` along the sent motion in [t0, t1], sampled every 2 ms (negative: inside). The
/// truth is the simulator's solid, not the perceived one the run used.
inline double sentOpenHandClearance(const workflow::GraspRun& run, const kinematics::ArmModel& arm,
                                    const grasp::ObjectShape& truth, double t0, double t1) {
  const auto tangents = grasp::sentTangents(run.trajectory, run.start_joints);
  const auto open = grasp::HandModel::nao(arm.side()).approachSolids();
  kinematics::ArmData data(arm);
  double d = 1e9;
  JointVector q, dq;
  for (double t = std::max(0.0, t0); t <= std::min(t1, run.trajectory.duration()); t += 0.002) {
    grasp::interpolate(run.trajectory, run.start_joints, tangents, t, q, dq);
    kinematics::forwardKinematics(arm, q, data);
    d = std::min(d, grasp::handClearance(grasp::placed(open, data.T_torso_link[3]), truth));
  }
  return d;
}

/// The true upright cylinder of radius `r`, height `h`, centred at `c` (torso frame).
inline grasp::ObjectShape trueCylinder(const Vec3& c, double r, double h) {
  grasp::ObjectShape s;
  s.model = grasp::ObjectShape::Model::kCylinder;
  s.T_torso_object = Pose::Identity();
  s.T_torso_object.translation() = c;
  s.size_m = Vec3(2 * r, 2 * r, h);
  return s;
}

}  // namespace naograsp::test
