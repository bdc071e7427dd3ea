#pragma once
/// \file Workspace analysis of the hand (paper section III): the reachable hand points by iterating over the
/// joint space and by the geometric method (Cartesian grid points accepted by the analytical position IK),
/// PCD/PLY export, and a reachability voxel map with O(1) queries.

#include <cstdint>
#include <string>
#include <vector>

#include "naograsp/core/progress.hpp"
#include "naograsp/kinematics/arm_model.hpp"

namespace naograsp::kinematics {

/// Joint-space iteration: the hand point for every configuration of a regular grid over the joint limits
/// with about `step_rad` between samples (each joint includes both limits). Wrist yaw is held at 0 (it
/// moves the hand point by at most 2 HandOffsetZ). Throws ConfigError if step_rad is not in (0, pi].
/// `progress`, if set, is told after each value of the first joint (done/total of its grid values).
std::vector<Vec3> sampleWorkspaceJointGrid(const ArmModel& model, double step_rad, const ProgressFn& progress = {});

/// Geometric method: the centres of a cubic grid with `spacing_m` around the shoulder (radius maxReach())
/// that the analytical position IK reaches within the joint limits. Throws ConfigError if spacing_m <= 0 or
/// the grid would exceed 2e7 cells. `progress`, if set, is told after each z layer of the grid.
std::vector<Vec3> sampleWorkspaceGeometric(const ArmModel& model, double spacing_m, const ProgressFn& progress = {});

/// Writes points as a binary PCD (x y z float) atomically. Throws IoError naming the path.
void writeWorkspacePcd(const std::string& path, const std::vector<Vec3>& points);
/// Writes points as a binary little-endian PLY (vertex x y z float) atomically. Throws IoError.
void writeWorkspacePly(const std::string& path, const std::vector<Vec3>& points);
/// Chooses PCD or PLY by the extension of `path` (".pcd"/".ply"); throws ConfigError for any other.
void writeWorkspaceCloud(const std::string& path, const std::vector<Vec3>& points);

/// Options of distanceToReachable.
struct ReachDistanceOptions {
  double tolerance_m = 1e-3;  ///< Stop once upper_bound_m - lower_bound_m <= this (> 0).
  int max_boxes = 20000;      ///< Budget of joint-space boxes; the bounds stay valid when it runs out.
};

/// Distance from a point to the reachable hand-point set {FK(q) : q within the limits} of `model` (all its
/// joints, so the wrist yaw of a 5-DOF arm too).
struct ReachDistance {
  double lower_bound_m = 0.0;  ///< Conservative: never larger than the true distance (certified bound).
  double upper_bound_m = 0.0;  ///< Attained: |FK(nearest_q) - p|, so never smaller than the true distance.
  JointVector nearest_q;       ///< In-limits joints whose hand point is nearest_point.
  Vec3 nearest_point = Vec3::Zero();  ///< Hand point of nearest_q (torso frame, m).
  int boxes = 0;               ///< Joint-space boxes examined.
  bool converged = false;      ///< upper_bound_m - lower_bound_m <= options.tolerance_m.
};

/// Distance (m) from `p_torso_m` to the set of hand points the arm reaches within its joint limits, as a
/// certified interval [lower_bound_m, upper_bound_m] no wider than options.tolerance_m (unless the box
/// budget runs out first; the bounds stay valid). Both are 0 when the position IK reaches p. Otherwise a
/// best-first branch and bound over joint-space boxes: each box's bound is |p - FK(c)| minus the first-order
/// motion towards p (|r . J_i| h_i at the box centre c) minus a second-order remainder (second derivatives
/// of the hand point are bounded by the distance from the hand to the joint axes), as in Lipschitz global
/// optimisation (Hansen, Jaumard & Lu, "Global optimization of univariate Lipschitz functions", 1992).
/// Non-finite p gives infinite bounds, converged false. Typically well under a millisecond.
ReachDistance distanceToReachable(const ArmModel& model, const Vec3& p_torso_m,
                                  const ReachDistanceOptions& options = {});

/// Voxel map of the reachable hand points in the torso frame. A voxel is reachable when the analytical
/// position IK (elbow yaw sampled over its range, wrist yaw 0) finds an in-limits solution for its centre;
/// an exact Euclidean distance transform (Felzenszwalb-Huttenlocher) is precomputed, so both queries are
/// O(1) look-ups.
class ReachabilityMap {
 public:
  /// Builds the map for `model` with cubic voxels of `voxel_m` (throws ConfigError if <= 0 or too many).
  /// `progress`, if set, is told after each z layer of the IK pass (the distance transform is quick).
  static ReachabilityMap build(const ArmModel& model, double voxel_m, const ProgressFn& progress = {});

  /// True if the voxel containing p (torso frame, m) is reachable.
  bool isReachable(const Vec3& p) const;
  /// Distance (m) from the centre of the voxel holding p to the nearest reachable voxel centre (so within
  /// half a voxel diagonal of the true distance to the reachable centres); 0 inside a reachable voxel.
  /// Outside the grid: distance to the grid box plus the value at the nearest boundary voxel.
  double distanceToReachable(const Vec3& p) const;

  double voxelSize() const { return voxel_m_; }
  /// Grid origin (minimum corner, torso frame) and size in voxels.
  const Vec3& origin() const { return origin_; }
  const Eigen::Vector3i& dims() const { return dims_; }
  /// Number of reachable voxels.
  std::size_t reachableCount() const { return reachable_count_; }
  /// Centres of the reachable voxels (for export).
  std::vector<Vec3> reachableCentres() const;

 private:
  ReachabilityMap() = default;
  std::size_t index(int x, int y, int z) const {
    return (static_cast<std::size_t>(z) * dims_.y() + y) * dims_.x() + x;
  }
  double voxel_m_ = 0.0;
  Vec3 origin_ = Vec3::Zero();
  Eigen::Vector3i dims_ = Eigen::Vector3i::Zero();
  std::vector<std::uint8_t> reachable_;
  std::vector<float> distance_m_;
  std::size_t reachable_count_ = 0;
};

}  // namespace naograsp::kinematics
