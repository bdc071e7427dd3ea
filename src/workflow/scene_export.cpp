// A grasp run's scene as data for viewers (scene_export.hpp).
#include "naograsp/workflow/scene_export.hpp"

#include <algorithm>
#include <cstdint>

#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/mapping/geometry.hpp"
#include "naograsp/mapping/occupancy_map.hpp"

namespace naograsp::workflow {

double tableTopZ(const GraspRun& r) {
  double base_z = 1e9;
  for (const Vec3& c : mapping::boxCorners(r.target_box_torso)) base_z = std::min(base_z, c.z());
  return base_z + r.map->config().resolution_m;
}

PlyCloud graspScenePly(const grasp::GraspConfig& c, const GraspRun& r) {
  PlyCloud ply;
  ply.comment = "naograsp grasp scene, torso frame (m): map voxels (table grey, obstacles brown), target box and "
                "centre (red), torso (blue), arm poses (green), hand path per segment (blue, purple, orange, green)";
  auto& edges = ply.edges;
  auto vertex = [&](const Vec3& p, int red, int green, int blue) {
    return ply.add(p, std::uint8_t(red), std::uint8_t(green), std::uint8_t(blue));
  };
  const double table_top = tableTopZ(r);
  for (const auto& l : r.map->occupiedLeaves()) {
    const bool obstacle = l.center.z() - 0.5 * l.size_m > table_top - 1e-9;
    if (obstacle) vertex(l.center, 150, 90, 50);
    else vertex(l.center, 160, 160, 160);
  }
  auto box = [&](const mapping::Box& b, int red, int green, int blue) {
    const std::size_t first = ply.points.size();
    for (const Vec3& c : mapping::boxCorners(b)) vertex(c, red, green, blue);
    for (int a = 0; a < 8; ++a)
      for (int bit : {1, 2, 4})
        if (!(a & bit)) edges.emplace_back(first + a, first + (a | bit));
  };
  box(r.target_box_torso, 220, 30, 30);
  vertex(r.target_center_torso, 220, 30, 30);
  box(c.collision.torso, 40, 90, 150);
  const auto arm = kinematics::ArmModel::nao(c.side, 4);
  kinematics::ArmData data(arm);
  const std::size_t stride = std::max<std::size_t>(1, r.trajectory.size() / 12);
  for (std::size_t k = 0; k < r.trajectory.size(); k += stride) {
    kinematics::forwardKinematics(arm, r.trajectory.joints[k], data);
    std::size_t prev = vertex(arm.shoulderPosition(), 90, 170, 90);
    for (int link : {1, 2, 3}) {
      const std::size_t v = vertex(data.T_torso_link[link].translation(), 90, 170, 90);
      edges.emplace_back(prev, v);
      prev = v;
    }
  }
  const int seg_rgb[4][3] = {{0, 60, 200}, {160, 0, 160}, {200, 120, 0}, {0, 160, 0}};  // kSegColour as RGB
  for (std::size_t sgi = 0; sgi < r.segments.size(); ++sgi) {
    const auto& hp = r.segments[sgi].hand_path;
    const int* col = seg_rgb[sgi % 4];
    for (std::size_t i = 0; i < hp.size(); ++i) {
      const std::size_t v = vertex(hp[i], col[0], col[1], col[2]);
      if (i > 0) edges.emplace_back(v - 1, v);
    }
  }
  return ply;
}

}  // namespace naograsp::workflow
