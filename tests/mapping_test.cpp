// Tests of the mapping module: octree building (fast insert against OctoMap's stock insert), exclusion of
// target and own-arm points, the distance field's bound, and the arm checkers on known geometry.
#include <gtest/gtest.h>

#include <array>

#include <cmath>
#include <filesystem>
#include <limits>

#include "../src/mapping/distance_transform.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/mapping/arm_collision.hpp"
#include "naograsp/mapping/distance_field.hpp"
#include "naograsp/mapping/geometry.hpp"
#include "naograsp/mapping/occupancy_map.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "test_support.hpp"

namespace naograsp::mapping {
namespace {

using kinematics::ArmModel;
using kinematics::Side;

JointVector randomState(const ArmModel& arm, Rng& rng) {
  JointVector q(arm.dof());
  for (int i = 0; i < arm.dof(); ++i) q[i] = rng.uniform(arm.lowerLimits()[i], arm.upperLimits()[i]);
  return q;
}

Box axisBox(const Vec3& lo, const Vec3& hi) {
  Box b;
  b.T_torso_box.translation() = 0.5 * (lo + hi);
  b.half_extents = 0.5 * (hi - lo);
  return b;
}

// Distance between a point and the solid cube of an occupied leaf.
double distanceToLeaf(const Vec3& p, const OccupiedLeaf& l) {
  return ((p - l.center).cwiseAbs() - Vec3::Constant(l.size_m / 2)).cwiseMax(0.0).norm();
}

using test::rayBox;

// A simulated depth camera at `origin` looking along +x (tilted down), seeing a table top (z = table_z)
// and axis-aligned boxes: the hit points of a w x h grid of rays.
std::vector<Vec3> simulateScan(const Vec3& origin, const std::vector<std::pair<Vec3, Vec3>>& boxes, double table_z,
                               int w = 160, int h = 120) {
  std::vector<Vec3> pts;
  const double pitch = 0.6;  // looking down
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const double ax = (u - w / 2.0) / w * 1.0, ay = (v - h / 2.0) / h * 0.75;
      Vec3 d(1.0, -ax, -ay);
      d = Eigen::AngleAxisd(pitch, Vec3::UnitY()) * d.normalized();
      double t = std::numeric_limits<double>::infinity();
      if (d.z() < -1e-9) t = (table_z - origin.z()) / d.z();
      for (const auto& [lo, hi] : boxes) t = std::min(t, rayBox(origin, d, lo, hi));
      if (std::isfinite(t) && t < 3.0) pts.push_back(origin + t * d);
    }
  return pts;
}

// ---------------------------------------------------------------------------------------------------------
// Geometry and distance transform

TEST(Geometry, SphereCoverContainsEveryCapsulePoint) {
  Rng rng(11);
  Sphere s[64];
  for (int trial = 0; trial < 200; ++trial) {
    Capsule c{Vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)),
              Vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)), rng.uniform(0.01, 0.1)};
    const int n = coverCapsule(c, rng.uniform(0.01, 0.2), s, 64);
    for (int k = 0; k < 200; ++k) {
      // A random point of the capsule: a point on the axis plus an offset inside the radius.
      const Vec3 axis = c.a + rng.uniform01() * (c.b - c.a);
      Vec3 off(rng.normal(0, 1), rng.normal(0, 1), rng.normal(0, 1));
      off = off.normalized() * c.radius * std::cbrt(rng.uniform01());
      const Vec3 p = axis + off;
      ASSERT_TRUE(containsPoint(c, p));
      bool covered = false;
      for (int i = 0; i < n && !covered; ++i) covered = (p - s[i].center).norm() <= s[i].radius + 1e-12;
      ASSERT_TRUE(covered) << "trial " << trial;
    }
  }
}

TEST(Geometry, BoxOverlapAgreesWithPointSamplesOfTheBoxes) {
  // Independent of the separating-axis formula: points of one box (a 15^3 grid through its solid, the faces
  // included) tested against the other box's half-widths. Separated pairs have no such point inside the
  // other box; pairs overlapping by more than the grid's spacing have one; the depth never exceeds either
  // box's smallest extent.
  Rng rng(42);
  int apart = 0, overlapping = 0;
  for (int trial = 0; trial < 400; ++trial) {
    auto randomBox = [&] {
      Box b;
      b.T_torso_box.linear() = Eigen::AngleAxisd(rng.uniform(0, 2 * kPi),
                                                 Vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)).normalized())
                                   .toRotationMatrix();
      b.T_torso_box.translation() = Vec3(rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05));
      b.half_extents = Vec3(rng.uniform(0.005, 0.04), rng.uniform(0.005, 0.04), rng.uniform(0.005, 0.04));
      return b;
    };
    const Box a = randomBox(), b = randomBox();
    const double o = boxOverlap(a, b);
    EXPECT_NEAR(o, boxOverlap(b, a), 1e-12);
    constexpr int kN = 15;
    bool inside = false;
    for (int i = 0; i < kN && !inside; ++i)
      for (int j = 0; j < kN && !inside; ++j)
        for (int k = 0; k < kN && !inside; ++k) {
          const Vec3 l = a.half_extents.cwiseProduct(Vec3(2.0 * i / (kN - 1) - 1, 2.0 * j / (kN - 1) - 1, 2.0 * k / (kN - 1) - 1));
          inside = distancePointBox(a.T_torso_box * l, b) <= 0.0;
        }
    const double spacing = 2.0 * a.half_extents.maxCoeff() / (kN - 1);
    if (o < 0) {
      ++apart;
      EXPECT_FALSE(inside) << "trial " << trial << ": overlap " << o;
    } else if (o > 2 * spacing) {
      ++overlapping;
      EXPECT_TRUE(inside) << "trial " << trial << ": overlap " << o;
    }
    // Moved apart by more than the two boxes' bounding radii they separate.
    Box far = b;
    far.T_torso_box.translation() += Vec3(0, 0, a.half_extents.norm() + b.half_extents.norm() + 0.1);
    EXPECT_LT(boxOverlap(a, far), 0.0);
  }
  EXPECT_GT(apart, 50);
  EXPECT_GT(overlapping, 50);
}

TEST(DistanceTransform, OneDimensionalMatchesBruteForce) {
  Rng rng(5);
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (int trial = 0; trial < 300; ++trial) {
    const int n = static_cast<int>(rng.uniformInt(1, 60));
    std::vector<float> f(n), ref(n), d(n), z(n + 1);
    std::vector<std::int64_t> v(n);
    for (int i = 0; i < n; ++i) f[i] = rng.uniform01() < 0.15 ? static_cast<float>(rng.uniformInt(0, 20)) : kInf;
    for (int q = 0; q < n; ++q) {
      ref[q] = kInf;
      for (int p = 0; p < n; ++p) ref[q] = std::min(ref[q], float((q - p) * (q - p)) + f[p]);
    }
    detail::squaredDistance1d(f.data(), n, 1, d.data(), v.data(), z.data());
    for (int q = 0; q < n; ++q) ASSERT_EQ(f[q], ref[q]) << "trial " << trial << " q " << q;
  }
}

TEST(DistanceTransform, SitesOnlyLinesMatchBruteForceAndTheEnvelope) {
  Rng rng(6);
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (int trial = 0; trial < 300; ++trial) {
    const int n = static_cast<int>(rng.uniformInt(1, 300));
    const double density = trial % 3 == 0 ? 0.01 : 0.2;  // some lines with no site at all
    std::vector<float> f(n), g(n), ref(n), d(n), z(n + 1);
    std::vector<std::int64_t> v(n);
    for (int i = 0; i < n; ++i) f[i] = g[i] = rng.uniform01() < density ? 0.0f : kInf;
    for (int q = 0; q < n; ++q) {
      ref[q] = kInf;
      for (int p = 0; p < n; ++p)
        if (f[p] == 0.0f) ref[q] = std::min(ref[q], float((q - p) * (q - p)));
    }
    detail::squaredDistanceToSites1d(f.data(), n);
    detail::squaredDistance1d(g.data(), n, 1, d.data(), v.data(), z.data());
    for (int q = 0; q < n; ++q) {
      ASSERT_EQ(f[q], ref[q]) << "trial " << trial << " q " << q;
      ASSERT_EQ(f[q], g[q]) << "trial " << trial << " q " << q;
    }
  }
}

TEST(DistanceTransform, SparseLinesGiveWhatTheWholeLineGives) {
  Rng rng(7);
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (int trial = 0; trial < 300; ++trial) {
    const int n = static_cast<int>(rng.uniformInt(1, 200));
    std::vector<float> f(n, kInf), d(n), z(n + 1), out(2 * n, -1.0f), val;
    std::vector<std::int64_t> v(n), pos;
    // Positions with a value, a few of them infinite (a "site plane" without a value on this line).
    for (int i = 0; i < n; ++i) {
      if (rng.uniform01() >= 0.2) continue;
      const float x = rng.uniform01() < 0.1 ? kInf : static_cast<float>(rng.uniformInt(0, 400));
      pos.push_back(i);
      val.push_back(x);
      f[i] = x;
    }
    detail::squaredDistanceSparse1d(pos.data(), val.data(), static_cast<std::int64_t>(pos.size()), n, out.data(), 2,
                                    v.data(), z.data());
    detail::squaredDistance1d(f.data(), n, 1, d.data(), v.data(), z.data());
    for (int q = 0; q < n; ++q) {
      ASSERT_EQ(out[2 * q], f[q]) << "trial " << trial << " q " << q;
      ASSERT_EQ(out[2 * q + 1], -1.0f) << "wrote outside its stride";
    }
  }
}

TEST(DistanceField, IsALowerBoundAndTightWithinOneCellDiagonal) {
  MapConfig cfg;
  cfg.resolution_m = 0.02;
  OccupancyMap map(cfg);
  Rng rng(21);
  for (int i = 0; i < 12; ++i) {
    const Vec3 lo(rng.uniform(-0.3, 0.25), rng.uniform(-0.3, 0.25), rng.uniform(-0.3, 0.25));
    map.addOccupiedBox(lo, lo + Vec3(rng.uniform(0.01, 0.08), rng.uniform(0.01, 0.08), rng.uniform(0.01, 0.08)));
  }
  const auto leaves = map.occupiedLeaves();
  ASSERT_FALSE(leaves.empty());
  for (int sub : {1, 2}) {
    DistanceFieldParams p;
    p.min_m = Vec3::Constant(-0.5);
    p.max_m = Vec3::Constant(0.5);
    p.subdivision = sub;
    const DistanceField field(map, p);
    for (int k = 0; k < 3000; ++k) {
      const Vec3 q(rng.uniform(-0.45, 0.45), rng.uniform(-0.45, 0.45), rng.uniform(-0.45, 0.45));
      double truth = std::numeric_limits<double>::infinity();
      for (const auto& l : leaves) truth = std::min(truth, distanceToLeaf(q, l));
      const double bound = field.lowerBound(q);
      ASSERT_LE(bound, truth + 1e-6) << "sub " << sub << " at " << q.transpose();
      ASSERT_GE(bound, truth - field.cellSize() * std::sqrt(3.0) - 1e-6) << "sub " << sub << " at " << q.transpose();
    }
    EXPECT_EQ(field.lowerBound(Vec3(5, 5, 5)), 0.0) << "outside the grid must be conservative";
  }
}

// Every cell of the field is exactly its definition: the distance from the cell to the nearest cell of the
// occupied voxels dilated by one cell (a 3x3x3 cube), as float(sqrt(squared cell distance) * cell size),
// computed here by brute force over the field's own voxel grid (boxes spread over few z planes, as a
// table is, and a field without any site).
TEST(DistanceField, EveryCellIsTheExactDistanceToTheDilatedSites) {
  MapConfig cfg;
  cfg.resolution_m = 0.02;
  OccupancyMap map(cfg);
  Rng rng(22);
  for (int i = 0; i < 6; ++i) {
    const Vec3 lo(rng.uniform(-0.2, 0.15), rng.uniform(-0.2, 0.15), i < 3 ? -0.1 : rng.uniform(-0.2, 0.15));
    map.addOccupiedBox(lo, lo + Vec3(rng.uniform(0.01, 0.08), rng.uniform(0.01, 0.08), rng.uniform(0.01, 0.05)));
  }
  for (int sub : {1, 2}) {
    DistanceFieldParams p;
    p.min_m = Vec3(-0.24, -0.22, -0.2);
    p.max_m = Vec3(0.22, 0.24, 0.2);
    p.subdivision = sub;
    const DistanceField field(map, p);
    const std::int64_t nx = field.nx(), ny = field.ny(), nz = field.nz();
    std::vector<std::array<std::int64_t, 3>> sites;
    for (std::int64_t z = 0; z < nz; ++z)
      for (std::int64_t y = 0; y < ny; ++y)
        for (std::int64_t x = 0; x < nx; ++x) {
          bool site = false;
          for (std::int64_t dz = -1; dz <= 1 && !site; ++dz)
            for (std::int64_t dy = -1; dy <= 1 && !site; ++dy)
              for (std::int64_t dx = -1; dx <= 1 && !site; ++dx) {
                const std::int64_t cx = x + dx, cy = y + dy, cz = z + dz;
                if (cx < 0 || cy < 0 || cz < 0 || cx >= nx || cy >= ny || cz >= nz) continue;
                site = field.voxelOccupied(cx / sub, cy / sub, cz / sub);
              }
          if (site) sites.push_back({x, y, z});
        }
    ASSERT_FALSE(sites.empty());
    ASSERT_LT(sites.size(), static_cast<std::size_t>(nx * ny * nz / 4)) << "the test wants free space too";
    int far = 0;
    for (std::int64_t z = 0; z < nz; ++z)
      for (std::int64_t y = 0; y < ny; ++y)
        for (std::int64_t x = 0; x < nx; ++x) {
          std::int64_t best = std::numeric_limits<std::int64_t>::max();
          for (const auto& s : sites)
            best = std::min(best, (s[0] - x) * (s[0] - x) + (s[1] - y) * (s[1] - y) + (s[2] - z) * (s[2] - z));
          const float expect = static_cast<float>(std::sqrt(double(best)) * field.cellSize());
          const Vec3 c = field.origin() + field.cellSize() * Vec3(x + 0.5, y + 0.5, z + 0.5);
          ASSERT_EQ(static_cast<float>(field.lowerBound(c)), expect) << "sub " << sub << " cell " << x << " " << y << " " << z;
          far += best > 25;
        }
    EXPECT_GT(far, 1000);
  }
  // No occupied voxel in the region: infinite everywhere inside the grid.
  DistanceFieldParams p;
  p.min_m = Vec3::Constant(2.0);
  p.max_m = Vec3::Constant(2.1);
  const DistanceField empty(map, p);
  EXPECT_EQ(empty.lowerBound(Vec3::Constant(2.05)), std::numeric_limits<double>::infinity());
}

// Over a ray-cast map (free space everywhere, pruned leaves) the field sees every occupied leaf and only
// those: the occupied-only walk of the octree must not miss a leaf behind free space. Checked against the
// map's own list of occupied leaves: the bound property, and the voxel grid cell by cell.
TEST(DistanceField, OnARayCastMapMatchesTheOccupiedLeavesAndItsVoxelGridIsTheirs) {
  const Vec3 origin(-0.1, 0.0, 0.35);
  const std::vector<std::pair<Vec3, Vec3>> boxes = {{Vec3(0.15, -0.15, 0.0), Vec3(0.25, -0.05, 0.12)},
                                                    {Vec3(0.10, 0.05, 0.0), Vec3(0.16, 0.11, 0.20)}};
  OccupancyMap map;
  map.insertScan(simulateScan(origin, boxes, 0.0), origin);
  ASSERT_GT(map.summary().free_leaves, 1000u) << "the map must hold free space";
  const auto leaves = map.occupiedLeaves();
  ASSERT_GT(leaves.size(), 200u);
  DistanceFieldParams p;
  p.min_m = Vec3(-0.2, -0.3, -0.1);
  p.max_m = Vec3(0.4, 0.3, 0.3);
  p.subdivision = 2;
  const DistanceField field(map, p);
  Rng rng(22);
  int tested = 0;
  for (int k = 0; k < 6000; ++k) {
    const Vec3 q(rng.uniform(-0.19, 0.39), rng.uniform(-0.29, 0.29), rng.uniform(-0.09, 0.29));
    double truth = std::numeric_limits<double>::infinity();
    for (const auto& l : leaves) truth = std::min(truth, distanceToLeaf(q, l));
    // The field ignores occupied space outside its region: only points whose nearest leaf is certainly
    // inside it are compared.
    const Vec3 far_end = field.origin() + field.cellSize() * Vec3(double(field.nx()), double(field.ny()), double(field.nz()));
    if (std::min((q - field.origin()).minCoeff(), (far_end - q).minCoeff()) <= truth + 0.02) continue;
    ++tested;
    const double bound = field.lowerBound(q);
    ASSERT_LE(bound, truth + 1e-6) << q.transpose();
    ASSERT_GE(bound, truth - field.cellSize() * std::sqrt(3.0) - 1e-6) << q.transpose();
  }
  EXPECT_GT(tested, 800);
  const double vs = field.voxelSize();
  ASSERT_DOUBLE_EQ(vs, map.config().resolution_m);
  std::size_t occupied = 0;
  for (std::int64_t z = 0; z < field.voxelsZ(); ++z)
    for (std::int64_t y = 0; y < field.voxelsY(); ++y)
      for (std::int64_t x = 0; x < field.voxelsX(); ++x) {
        const Vec3 c = field.origin() + vs * Vec3(x + 0.5, y + 0.5, z + 0.5);
        bool in_leaf = false;
        for (const auto& l : leaves) in_leaf = in_leaf || ((c - l.center).cwiseAbs().maxCoeff() < l.size_m / 2);
        ASSERT_EQ(field.voxelOccupied(x, y, z), in_leaf) << c.transpose();
        occupied += in_leaf;
      }
  EXPECT_GT(occupied, 200u);
  EXPECT_FALSE(field.voxelOccupied(-1, 0, 0));
}

// ---------------------------------------------------------------------------------------------------------
// Map building

TEST(OccupancyMap, ConfigRejectsBadValuesNamingTheField) {
  MapConfig c;
  c.resolution_m = 0;
  try {
    c.validate("m.yaml");
    FAIL() << "resolution 0 accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("m.yaml: resolution_m = 0"), std::string::npos) << e.what();
  }
  c = MapConfig();
  c.prob_hit = 0.4;
  EXPECT_THROW(c.validate(), ConfigError);
  const std::string dir = test::makeTempDir("mapcfg");
  writeFileAtomic(dir + "/a.yaml", "resolution_m: 0.02\nbogus: 1\n");
  try {
    loadMapConfig(dir + "/a.yaml");
    FAIL() << "unknown key accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("bogus"), std::string::npos) << e.what();
  }
  writeFileAtomic(dir + "/b.yaml", "resolution_m: 0.02\nmax_range_m: 2\n");
  EXPECT_DOUBLE_EQ(loadMapConfig(dir + "/b.yaml").resolution_m, 0.02);
  std::filesystem::remove_all(dir);
}

TEST(OccupancyMap, FastInsertMarksHitsOccupiedAndRaysFreeLikeStock) {
  const Vec3 origin(0.0, 0.0, 0.35);
  const std::vector<std::pair<Vec3, Vec3>> boxes = {{Vec3(0.35, -0.15, 0.0), Vec3(0.45, -0.05, 0.12)},
                                                    {Vec3(0.30, 0.05, 0.0), Vec3(0.36, 0.11, 0.20)}};
  const auto pts = simulateScan(origin, boxes, 0.0);
  ASSERT_GT(pts.size(), 5000u);
  OccupancyMap fast, stock;
  const auto sf = fast.insertScan(pts, origin, InsertMethod::kFast);
  stock.insertScan(pts, origin, InsertMethod::kStock);
  EXPECT_EQ(sf.finite_points, pts.size());
  // Every hit is occupied in both.
  for (const Vec3& p : pts) {
    ASSERT_TRUE(fast.isOccupied(p)) << p.transpose();
    // OctoMap rounds to float: a point on a voxel face may land in the neighbour there.
    const Vec3 f = p / 0.01;
    if (((f.array() - f.array().round()).abs() > 1e-4).all()) {
      ASSERT_TRUE(stock.isOccupied(p)) << p.transpose();
    }
  }
  // The middle of each ray is known free (not occupied) in ours.
  for (std::size_t i = 0; i < pts.size(); i += 37) {
    const Vec3 mid = origin + 0.5 * (pts[i] - origin);
    ASSERT_TRUE(fast.isKnown(mid));
    ASSERT_FALSE(fast.isOccupied(mid)) << mid.transpose();
  }
  // Nearly the same occupied set (OctoMap's float rounding moves points on voxel faces) and free volume
  // (ours casts to voxel centres, stock to the points).
  const auto a = fast.summary(), b = stock.summary();
  EXPECT_NEAR(double(a.occupied_voxels), double(b.occupied_voxels), 0.01 * double(b.occupied_voxels));
  EXPECT_NEAR(double(a.free_voxels), double(b.free_voxels), 0.05 * double(b.free_voxels));
}

// excludePoints keeps exactly the points outside every grown region (rotated boxes and capsules), in order,
// whatever shortcut it takes inside: compared with the definition on random points near the regions' edges.
TEST(OccupancyMap, ExcludePointsEqualsItsDefinition) {
  Rng rng(24);
  for (int trial = 0; trial < 20; ++trial) {
    ExclusionRegions ex;
    ex.margin_m = rng.uniform(0.0, 0.03);
    for (int i = 0; i < 2; ++i) {
      Box b;
      b.T_torso_box = Pose(Eigen::AngleAxisd(rng.uniform(0, 3), Vec3(rng.uniform(-1, 1), 1, 0).normalized()));
      b.T_torso_box.translation() = Vec3(rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2));
      b.half_extents = Vec3(rng.uniform(0.01, 0.1), rng.uniform(0.01, 0.1), rng.uniform(0.01, 0.1));
      ex.boxes.push_back(b);
      const Vec3 a(rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2));
      ex.capsules.push_back({a, a + Vec3(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1)),
                             rng.uniform(0.01, 0.05)});
    }
    std::vector<Vec3> pts, expected;
    for (int k = 0; k < 4000; ++k) {
      const Vec3 p(rng.uniform(-0.35, 0.35), rng.uniform(-0.35, 0.35), rng.uniform(-0.35, 0.35));
      pts.push_back(p);
      bool drop = false;
      for (const Box& b : ex.boxes) drop = drop || distancePointBox(p, b) <= ex.margin_m;
      for (const Capsule& c : ex.capsules) drop = drop || distancePointSegment(p, c.a, c.b) <= c.radius + ex.margin_m;
      if (!drop) expected.push_back(p);
    }
    std::size_t removed = 0;
    const auto kept = excludePoints(pts, ex, &removed);
    ASSERT_EQ(kept.size(), expected.size()) << "trial " << trial;
    for (std::size_t i = 0; i < kept.size(); ++i) ASSERT_EQ(kept[i], expected[i]) << "trial " << trial;
    EXPECT_EQ(removed, pts.size() - kept.size());
    EXPECT_GT(removed, 0u);
  }
}

TEST(OccupancyMap, TargetAndOwnArmPointsAreExcluded) {
  const Vec3 origin(0.0, 0.0, 0.35);
  const Vec3 obs_lo(0.35, -0.15, 0.0), obs_hi(0.45, -0.05, 0.12);
  const Vec3 tgt_lo(0.30, 0.05, 0.0), tgt_hi(0.36, 0.11, 0.20);
  const auto pts = simulateScan(origin, {{obs_lo, obs_hi}, {tgt_lo, tgt_hi}}, 0.0);
  ExclusionRegions ex;
  ex.boxes.push_back(axisBox(tgt_lo, tgt_hi));
  ex.margin_m = 0.02;
  std::size_t removed = 0;
  const auto kept = excludePoints(pts, ex, &removed);
  ASSERT_GT(removed, 100u);
  OccupancyMap with_target, without_target;
  with_target.insertScan(pts, origin);
  without_target.insertScan(kept, origin);
  const auto leaves = without_target.occupiedLeaves();
  const Box grown = axisBox(tgt_lo - Vec3::Constant(0.01), tgt_hi + Vec3::Constant(0.01));
  for (const auto& l : leaves) ASSERT_FALSE(containsPoint(grown, l.center)) << "target voxel at " << l.center.transpose();
  std::size_t target_in_full = 0;
  for (const auto& l : with_target.occupiedLeaves()) target_in_full += containsPoint(grown, l.center);
  EXPECT_GT(target_in_full, 50u) << "the scan must see the target for this test to mean anything";
  // The obstacle's visible surface is in the map.
  std::size_t obstacle_hits = 0, obstacle_occ = 0;
  const Box obs = axisBox(obs_lo - Vec3::Constant(1e-6), obs_hi + Vec3::Constant(1e-6));
  for (const Vec3& p : kept)
    if (containsPoint(obs, p)) {
      ++obstacle_hits;
      obstacle_occ += without_target.isOccupied(p);
    }
  ASSERT_GT(obstacle_hits, 100u);
  EXPECT_EQ(obstacle_occ, obstacle_hits);

  // Own arm: points on the arm's capsule surfaces at a joint state disappear, others stay.
  const ArmModel arm = ArmModel::nao(Side::kRight, 5);
  const ArmCollisionConfig acfg = defaultArmCollisionConfig(Side::kRight);
  JointVector q(5);
  q << 0.3, -0.2, 0.5, 0.6, 0.0;
  const auto caps = armCapsules(arm, acfg, q);
  std::vector<Vec3> arm_pts;
  Rng rng(3);
  for (const auto& c : caps)
    for (int i = 0; i < 200; ++i) {
      const Vec3 axis = c.a + rng.uniform01() * (c.b - c.a);
      Vec3 off = Vec3(rng.normal(0, 1), rng.normal(0, 1), rng.normal(0, 1)).normalized() * c.radius;
      arm_pts.push_back(axis + off);
    }
  const std::size_t n_arm = arm_pts.size();
  arm_pts.push_back(Vec3(0.5, 0.5, 0.5));
  ExclusionRegions own;
  own.capsules.assign(caps.begin(), caps.end());
  own.margin_m = 0.01;
  const auto left = excludePoints(arm_pts, own, &removed);
  EXPECT_EQ(removed, n_arm);
  ASSERT_EQ(left.size(), 1u);
}

TEST(OccupancyMap, BinaryFileRoundTripKeepsCounts) {
  OccupancyMap map;
  map.addOccupiedBox(Vec3(0.1, 0.1, 0.1), Vec3(0.2, 0.15, 0.3));
  const std::string dir = test::makeTempDir("mapbt");
  map.writeBinary(dir + "/m.bt");
  const OccupancyMap back = OccupancyMap::readBinary(dir + "/m.bt");
  EXPECT_EQ(back.summary().occupied_voxels, map.summary().occupied_voxels);
  EXPECT_EQ(map.summary().occupied_voxels, 10u * 5u * 20u);
  EXPECT_TRUE(back.isOccupied(Vec3(0.15, 0.12, 0.2)));
  writeFileAtomic(dir + "/bad.bt", "not a tree\n");
  EXPECT_THROW(OccupancyMap::readBinary(dir + "/bad.bt"), IoError);
  EXPECT_THROW(OccupancyMap::readBinary(dir + "/missing.bt"), IoError);
  std::filesystem::remove_all(dir);
}

// ---------------------------------------------------------------------------------------------------------
// Arm checkers

struct Checkers {
  std::shared_ptr<OccupancyMap> map;
  std::unique_ptr<ArmStateChecker> fast, exact, both;
};

Checkers makeCheckers(const ArmModel& arm, const ArmCollisionConfig& cfg, std::shared_ptr<OccupancyMap> map) {
  Checkers c;
  c.map = map;
  c.fast = std::make_unique<ArmStateChecker>(arm, cfg, map, CheckMode::kFast);
  c.exact = std::make_unique<ArmStateChecker>(arm, cfg, map, CheckMode::kExact);
  c.both = std::make_unique<ArmStateChecker>(arm, cfg, map, CheckMode::kFastThenExact);
  return c;
}

TEST(ArmChecker, KnownBoxCollidesWhenOverlappedAndIsFreeWhenClear) {
  const ArmModel arm = ArmModel::nao(Side::kRight, 4);
  ArmCollisionConfig cfg = defaultArmCollisionConfig(Side::kRight);
  cfg.self_collision = false;  // the map alone
  Rng rng(8);
  int overlapped = 0, clear = 0;
  for (int trial = 0; trial < 40; ++trial) {
    // A 4 cm box of voxels centred on the hand point of a random state (kinematics' FK, not ours).
    const JointVector q = randomState(arm, rng);
    const Vec3 hand = kinematics::handPosition(arm, q);
    auto map = std::make_shared<OccupancyMap>();
    map->addOccupiedBox(hand - Vec3::Constant(0.02), hand + Vec3::Constant(0.02));
    const Checkers c = makeCheckers(arm, cfg, map);
    ASSERT_FALSE(c.fast->isValid(q)) << "trial " << trial;
    ASSERT_FALSE(c.exact->isValid(q)) << "trial " << trial;
    ASSERT_EQ(c.exact->explain(q), CollisionKind::kMap);
    ++overlapped;
    // Other states whose link points (shoulder, elbow, wrist, hand: FK) and capsule axes stay further
    // than radius + margin + 2 cm (one voxel and the fast checker's slack) from the box are free in both.
    for (int k = 0; k < 50; ++k) {
      const JointVector q2 = randomState(arm, rng);
      kinematics::ArmData data(arm);
      kinematics::forwardKinematics(arm, q2, data);
      const Vec3 s = data.T_torso_link[0].translation(), e = data.T_torso_link[1].translation(),
                 w = data.T_torso_link[2].translation();
      const Pose& H = data.T_torso_link[3];
      const Vec3 tip = H.translation() + H.linear().col(0) * cfg.hand_extension_m;
      const Box box = axisBox(hand - Vec3::Constant(0.02), hand + Vec3::Constant(0.02));
      double clearance = std::numeric_limits<double>::infinity();
      for (auto [a, b] : {std::pair{s, e}, std::pair{e, w}, std::pair{w, tip}})
        for (int i = 0; i <= 100; ++i) clearance = std::min(clearance, distancePointBox(a + (b - a) * (i / 100.0), box));
      const double needed = cfg.hand_radius_m + cfg.safety_margin_m + 0.02;
      if (clearance <= needed) continue;
      ++clear;
      ASSERT_TRUE(c.fast->isValid(q2)) << "clearance " << clearance;
      ASSERT_TRUE(c.exact->isValid(q2)) << "clearance " << clearance;
    }
  }
  EXPECT_EQ(overlapped, 40);
  EXPECT_GT(clear, 500);
}

TEST(ArmChecker, SelfCollisionWithTheTorsoIsFound) {
  const ArmModel arm = ArmModel::nao(Side::kRight, 4);
  const ArmCollisionConfig cfg = defaultArmCollisionConfig(Side::kRight);
  const Checkers c = makeCheckers(arm, cfg, nullptr);
  // Arm hanging down along the body and arm straight forward: free.
  JointVector down(4), forward(4);
  down << kPi / 2, -0.1, 0.0, 0.05;
  forward << 0.0, -0.1, 0.0, 0.05;
  EXPECT_TRUE(c.fast->isValid(down));
  EXPECT_TRUE(c.exact->isValid(down));
  EXPECT_TRUE(c.exact->isValid(forward));
  EXPECT_TRUE(c.fast->isValid(forward));
  // Every random state whose hand point (kinematics' FK) lies inside the torso box collides with it.
  Rng rng(4);
  int inside = 0;
  for (int k = 0; k < 200000 && inside < 200; ++k) {
    const JointVector q = randomState(arm, rng);
    if (!containsPoint(cfg.torso, kinematics::handPosition(arm, q))) continue;
    ++inside;
    ASSERT_EQ(c.exact->explain(q), CollisionKind::kSelf) << q.transpose();
    ASSERT_FALSE(c.fast->isValid(q)) << q.transpose();
  }
  EXPECT_GT(inside, 20) << "the hand must be able to reach into the torso box";
  // Without self-collision the same states are free (no map): the torso was what they hit.
  ArmCollisionConfig off = cfg;
  off.self_collision = false;
  const ArmStateChecker no_self(arm, off, nullptr, CheckMode::kExact);
  rng = Rng(4);
  for (int k = 0; k < 200000; ++k) {
    const JointVector q = randomState(arm, rng);
    if (!containsPoint(cfg.torso, kinematics::handPosition(arm, q))) continue;
    ASSERT_TRUE(no_self.isValid(q));
    break;
  }
}

TEST(ArmChecker, TableHalfSpaceAndJointLimits) {
  const ArmModel arm = ArmModel::nao(Side::kRight, 4);
  ArmCollisionConfig cfg = defaultArmCollisionConfig(Side::kRight);
  cfg.has_table = true;
  cfg.table.normal = Vec3::UnitZ();
  cfg.table.offset = 0.0;
  const Checkers c = makeCheckers(arm, cfg, nullptr);
  Rng rng(6);
  for (int k = 0; k < 2000; ++k) {
    const JointVector q = randomState(arm, rng);
    if (kinematics::handPosition(arm, q).z() < -0.01) {
      ASSERT_FALSE(c.fast->isValid(q));
      ASSERT_FALSE(c.exact->isValid(q));
    }
  }
  JointVector out(4);
  out << 3.0, 0, 0, 0.1;
  EXPECT_FALSE(c.fast->isValid(out));
  EXPECT_EQ(c.exact->explain(out), CollisionKind::kJointLimits);
  EXPECT_FALSE(c.fast->isValid(JointVector::Zero(5)));
}

// A cluttered map around the arm: random boxes within reach of the right shoulder.
std::shared_ptr<OccupancyMap> clutter(Rng& rng, int n_boxes) {
  auto map = std::make_shared<OccupancyMap>();
  for (int i = 0; i < n_boxes; ++i) {
    const Vec3 c(rng.uniform(-0.1, 0.35), rng.uniform(-0.4, 0.1), rng.uniform(-0.15, 0.35));
    const Vec3 h(rng.uniform(0.005, 0.04), rng.uniform(0.005, 0.04), rng.uniform(0.005, 0.04));
    map->addOccupiedBox(c - h, c + h);
  }
  return map;
}

// The right arm's checkers in a random clutter of 25 solids, bare and holding a 4 x 5 x 6 cm box 3 cm in
// front of the hand: pairs() gives (fast-then-exact, FCL alone) for both.
struct CarryCheckers {
  Checkers c;
  HeldObject held;
  std::unique_ptr<ArmStateChecker> carry_both, carry_exact;
  /// The held object and two finger-like hand solids, one turned (grown by the margin in both checkers).
  std::unique_ptr<ArmStateChecker> hand_both, hand_exact;
  CarryCheckers(const ArmModel& arm, Rng& rng)
      : c(makeCheckers(arm, defaultArmCollisionConfig(Side::kRight), clutter(rng, 25))) {
    held.attached = true;
    held.T_hand_object.translation() = Vec3(0.03, 0.0, 0.0);
    held.half_extents = Vec3(0.02, 0.025, 0.03);
    carry_both = std::make_unique<ArmStateChecker>(*c.both, held);
    carry_exact = std::make_unique<ArmStateChecker>(*c.exact, held);
    std::vector<HeldObject> fingers(2);
    fingers[0].T_hand_object.translation() = Vec3(0.04, 0.03, 0.0);
    fingers[0].half_extents = Vec3(0.025, 0.006, 0.008);
    fingers[1].T_hand_object = Eigen::AngleAxisd(0.6, Vec3(0.3, 0.2, 1.0).normalized()) * Pose::Identity();
    fingers[1].T_hand_object.translation() = Vec3(0.035, -0.03, 0.01);
    fingers[1].half_extents = Vec3(0.02, 0.005, 0.007);
    for (auto& f : fingers) f.attached = true;
    hand_both = std::make_unique<ArmStateChecker>(*c.both, held, fingers);
    hand_exact = std::make_unique<ArmStateChecker>(*c.exact, held, fingers);
  }
  std::vector<std::pair<const ArmStateChecker*, const ArmStateChecker*>> pairs() const {
    return {{c.both.get(), c.exact.get()}, {carry_both.get(), carry_exact.get()}, {hand_both.get(), hand_exact.get()}};
  }
};

TEST(ArmChecker, FastIsConservativeAgainstFclOnRandomStates) {
  const ArmModel arm = ArmModel::nao(Side::kRight, 5);
  const ArmCollisionConfig cfg = defaultArmCollisionConfig(Side::kRight);
  Rng rng(12);
  const Checkers c = makeCheckers(arm, cfg, clutter(rng, 25));
  const int n = 100000;
  int exact_hits = 0, disagreements = 0;
  for (int k = 0; k < n; ++k) {
    const JointVector q = randomState(arm, rng);
    const bool fast_free = c.fast->isValid(q);
    const bool exact_free = c.exact->isValid(q);
    ASSERT_TRUE(!fast_free || exact_free) << "fast called a colliding state free: " << q.transpose();
    const FastVerdict v = c.fast->fast()->classify(q);
    ASSERT_TRUE(v != FastVerdict::kFree || exact_free) << q.transpose();
    ASSERT_TRUE(v != FastVerdict::kCollision || !exact_free) << "certain collision that FCL calls free: " << q.transpose();
    ASSERT_EQ(v == FastVerdict::kFree, fast_free);
    exact_hits += !exact_free;
    disagreements += (fast_free != exact_free);
    if (k % 10 == 0) {
      ASSERT_EQ(c.both->isValid(q), exact_free) << "fast-then-exact must equal FCL";
    }
  }
  EXPECT_GT(exact_hits, n / 20) << "the clutter must matter";
  EXPECT_GT(n - exact_hits, n / 5);
  RecordProperty("disagreement_rate", std::to_string(double(disagreements) / n));
  std::printf("[ info ] %d random states: FCL collisions %d, fast-only collisions %d (%.3f%%)\n", n, exact_hits,
              disagreements, 100.0 * disagreements / n);
}

// The fast checker skips, per arm part, the scene solids beyond the part's bounding ball; its answers must
// equal a brute-force test of every sphere of the cover against every solid (table, boxes, spheres).
TEST(ArmChecker, FastCheckerEqualsEverySphereAgainstEverySolid) {
  const ArmModel arm = ArmModel::nao(Side::kRight, 4);
  ArmCollisionConfig cfg = defaultArmCollisionConfig(Side::kRight);
  cfg.self_collision = false;
  cfg.has_table = true;
  cfg.table.normal = Vec3::UnitZ();
  cfg.table.offset = -0.12;
  cfg.static_boxes = {axisBox(Vec3(0.12, -0.2, 0.0), Vec3(0.25, -0.05, 0.08)),
                      axisBox(Vec3(0.0, -0.35, 0.05), Vec3(0.1, -0.25, 0.2))};
  Box turned = axisBox(Vec3(0.15, -0.1, -0.1), Vec3(0.25, 0.0, 0.0));
  turned.T_torso_box.linear() = Eigen::AngleAxisd(0.6, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  cfg.static_boxes.push_back(turned);
  cfg.static_spheres = {{Vec3(0.2, -0.25, 0.15), 0.04}, {Vec3(0.05, -0.2, -0.05), 0.03}};
  const FastArmChecker fast(arm, cfg, nullptr);
  constexpr double kEps = 1e-6, kSure = 1e-4;  // the checker's slack and "certain" margin
  Rng rng(23);
  int hits = 0, unsure = 0;
  for (int k = 0; k < 20000; ++k) {
    const JointVector q = randomState(arm, rng);
    const auto caps = armCapsules(arm, cfg, q);
    bool hit = false, certain = false, close = false;
    for (int p = 0; p < kNumArmParts; ++p) {
      const int n = fast.spheresPerPart(static_cast<ArmPart>(p));
      const double r = fast.sphereRadius(static_cast<ArmPart>(p)), R = caps[p].radius;
      for (int i = 0; i < n; ++i) {
        const Vec3 c = caps[p].a + (caps[p].b - caps[p].a) * (double(i) / (n - 1));
        std::vector<double> d = {signedDistance(cfg.table, c)};
        for (const Box& b : cfg.static_boxes) d.push_back(distancePointBox(c, b));
        for (const Sphere& sp : cfg.static_spheres) d.push_back((c - sp.center).norm() - sp.radius);
        for (const double x : d) {
          hit |= x <= r + kEps;
          certain |= x < R - kSure;
          close |= x <= r + kEps;
        }
      }
    }
    ASSERT_EQ(fast.isFree(q), !hit) << q.transpose();
    const FastVerdict v = fast.classify(q);
    const FastVerdict want = certain ? FastVerdict::kCollision : close ? FastVerdict::kUnsure : FastVerdict::kFree;
    ASSERT_EQ(v, want) << q.transpose();
    hits += hit;
    unsure += v == FastVerdict::kUnsure;
  }
  EXPECT_GT(hits, 1000);  // the solids matter
  EXPECT_LT(hits, 19000);
  EXPECT_GT(unsure, 10);
}

// The fast-then-exact checker sends FCL only the parts whose sphere cover the fast checker could not clear;
// each cleared part must be free for FCL on its own, and the verdict must equal FCL's on the whole arm,
// with and without a held object. The hand point test (a hand certainly in collision) must be confirmed
// by FCL for every arm state that puts the hand there.
TEST(ArmChecker, FastThenExactAsksFclOnlyAboutUnsurePartsAndStillEqualsFcl) {
  const ArmModel arm = ArmModel::nao(Side::kRight, 4);
  Rng rng(41);
  const CarryCheckers cc(arm, rng);
  const Checkers& c = cc.c;
  int unsure = 0, partial = 0, blocked = 0;
  for (int k = 0; k < 20000; ++k) {
    const JointVector q = randomState(arm, rng);
    for (const auto& [both, exact_ptr] : cc.pairs()) {
      const ArmStateChecker& exact = *exact_ptr;
      ASSERT_EQ(both->isValid(q), exact.isValid(q)) << q.transpose();
      unsigned parts = 0;
      if (both->fast()->classify(q, parts) != FastVerdict::kUnsure) continue;
      ++unsure;
      ASSERT_NE(parts, 0u);
      if (parts != FclArmChecker::kAllParts) ++partial;
      for (int p = 0; p <= kNumArmParts; ++p) {
        if ((parts >> p) & 1u) continue;
        ASSERT_EQ(exact.exact()->check(q, 1u << p), CollisionKind::kNone) << "part " << p << " " << q.transpose();
      }
    }
    const Vec3 hand = kinematics::handPosition(arm, q);
    if (c.both->handPointBlocked(hand)) {
      ++blocked;
      ASSERT_NE(c.exact->explain(q), CollisionKind::kNone) << q.transpose();
    }
  }
  EXPECT_GT(unsure, 500);
  EXPECT_GT(partial, unsure / 2) << "most unsure states should leave some part to the fast checker";
  EXPECT_GT(blocked, 200);
}

// The exact refinement of unsure states: every part it clears is free for FCL on its own, every state it
// calls colliding collides for FCL, and it decides most of what the field's bound left unsure (with and
// without a held object and hand solids, whose bit it decides as boxes against the voxels and solids).
TEST(ArmChecker, RefinedUnsurePartsAgreeWithFclAndMostAreDecided) {
  const ArmModel arm = ArmModel::nao(Side::kRight, 4);
  Rng rng(43);
  const CarryCheckers cc(arm, rng);
  int unsure_parts = 0, decided_parts = 0, collisions = 0, unsure_held = 0, decided_held = 0;
  for (int k = 0; k < 20000; ++k) {
    const JointVector q = randomState(arm, rng);
    for (const auto& [both, exact_ptr] : cc.pairs()) {
      const ArmStateChecker& exact = *exact_ptr;
      unsigned parts = 0;
      if (both->fast()->classify(q, parts) != FastVerdict::kUnsure) continue;
      const unsigned before = parts;
      const FastVerdict v = both->fast()->refineUnsure(q, parts);
      if (v == FastVerdict::kCollision) {
        ++collisions;
        ASSERT_NE(exact.exact()->check(q), CollisionKind::kNone) << q.transpose();
        continue;
      }
      ASSERT_EQ(parts & ~before, 0u) << "refinement only clears bits";
      for (int p = 0; p <= kNumArmParts; ++p) {
        if (!((before >> p) & 1u)) continue;
        ++(p == kNumArmParts ? unsure_held : unsure_parts);
        if ((parts >> p) & 1u) continue;
        ++(p == kNumArmParts ? decided_held : decided_parts);
        ASSERT_EQ(exact.exact()->check(q, 1u << p), CollisionKind::kNone) << "part " << p << " " << q.transpose();
      }
      EXPECT_EQ(v == FastVerdict::kFree, parts == 0u);
    }
  }
  EXPECT_GT(collisions, 200);
  EXPECT_GT(unsure_parts, 500);
  EXPECT_GT(decided_parts, unsure_parts / 2) << "most unsure parts should be decided without FCL";
  EXPECT_GT(unsure_held, 500);
  EXPECT_GT(decided_held, unsure_held / 2) << "most unsure held-object and hand-solid bits should be decided";
}

TEST(ArmChecker, MotionChecksFindAnObstacleBetweenFreeEnds) {
  const ArmModel arm = ArmModel::nao(Side::kRight, 4);
  ArmCollisionConfig cfg = defaultArmCollisionConfig(Side::kRight);
  JointVector a(4), b(4), mid(4);
  a << 0.0, -1.2, 0.0, 0.1;
  b << 0.0, 0.2, 0.0, 0.1;
  mid = 0.5 * (a + b);
  const Vec3 hand_mid = kinematics::handPosition(arm, mid);
  auto map = std::make_shared<OccupancyMap>();
  map->addOccupiedBox(hand_mid - Vec3::Constant(0.015), hand_mid + Vec3::Constant(0.015));
  const Checkers c = makeCheckers(arm, cfg, map);
  for (const auto* ch : {c.fast.get(), c.exact.get(), c.both.get()}) {
    ASSERT_TRUE(ch->isValid(a));
    ASSERT_TRUE(ch->isValid(b));
    EXPECT_FALSE(ch->isValid(mid));
    EXPECT_FALSE(ch->isMotionValid(a, b));
    EXPECT_FALSE(ch->isMotionValid(b, a));
  }
  // Edges the checker accepts re-validate at 4x finer resolution with the exact checker.
  Rng rng(9);
  const Checkers r = makeCheckers(arm, cfg, clutter(rng, 10));
  int accepted = 0;
  for (int k = 0; k < 300; ++k) {
    const JointVector q0 = randomState(arm, rng);
    const JointVector q1 = q0 + 0.3 * (randomState(arm, rng) - q0);
    if (!r.both->isMotionValid(q0, q1)) continue;
    ++accepted;
    const int n = static_cast<int>(std::ceil((q1 - q0).cwiseAbs().maxCoeff() / (cfg.motion_resolution_rad / 4)));
    for (int i = 0; i <= n; ++i) ASSERT_TRUE(r.exact->isValid(q0 + (q1 - q0) * (double(i) / std::max(n, 1))));
  }
  EXPECT_GT(accepted, 20);
}

// A stop request is honoured inside one long motion check: the edge (1.4 rad at the finest accepted
// resolution, 0.001 rad: 1,400 states) answers "not valid" after at most 512 states instead of checking
// them all, in every mode; without the request the same free edge is valid.
TEST(ArmChecker, StopRequestEndsALongMotionCheckAsNotValid) {
  const ArmModel arm = ArmModel::nao(Side::kRight, 4);
  ArmCollisionConfig cfg = defaultArmCollisionConfig(Side::kRight);
  cfg.motion_resolution_rad = 0.001;
  JointVector a(4), b(4);
  a << 0.0, -1.2, 0.0, 0.1;
  b << 0.0, 0.2, 0.0, 0.1;
  auto map = std::make_shared<OccupancyMap>();
  map->addOccupiedBox(Vec3(0.5, 0.5, 0.5), Vec3(0.52, 0.52, 0.52));  // far from the arm
  Checkers c = makeCheckers(arm, cfg, map);
  for (ArmStateChecker* ch : {c.fast.get(), c.exact.get(), c.both.get()}) {
    SCOPED_TRACE(static_cast<int>(ch->mode()));
    int polls = 0;
    ch->setCancel([&polls] { return ++polls >= 2; });
    EXPECT_FALSE(ch->isMotionValid(a, b));
    EXPECT_EQ(polls, 2) << "the check went on after the stop request";
    EXPECT_FALSE(ch->isMotionValidBetweenValid(a, b));
    const int after_second = polls;
    ch->setCancel([&polls] { ++polls; return false; });
    EXPECT_TRUE(ch->isMotionValid(a, b));
    ch->setCancel({});
    EXPECT_GE(polls, after_second + 5) << "polled every 256 states";
  }
}

TEST(ArmChecker, CartesianHelpers) {
  const ArmModel arm = ArmModel::nao(Side::kRight, 4);
  const ArmCollisionConfig cfg = defaultArmCollisionConfig(Side::kRight);
  auto map = std::make_shared<OccupancyMap>();
  map->addOccupiedBox(Vec3(0.15, -0.15, 0.05), Vec3(0.19, -0.11, 0.09));
  const ArmStateChecker both(arm, cfg, map, CheckMode::kFastThenExact);
  const ArmStateChecker fast(arm, cfg, map, CheckMode::kFast);
  EXPECT_FALSE(both.isSphereFree(Vec3(0.17, -0.13, 0.07), 0.005));
  EXPECT_TRUE(both.isSphereFree(Vec3(0.17, -0.13, 0.15), 0.02));
  EXPECT_FALSE(both.isSegmentFree(Vec3(0.17, -0.3, 0.07), Vec3(0.17, 0.0, 0.07), 0.01));
  EXPECT_TRUE(both.isSegmentFree(Vec3(0.17, -0.3, 0.2), Vec3(0.17, 0.0, 0.2), 0.01));
  EXPECT_FALSE(fast.isSegmentFree(Vec3(0.17, -0.3, 0.07), Vec3(0.17, 0.0, 0.07), 0.01));
  EXPECT_NEAR(both.clearanceLowerBound(Vec3(0.17, -0.13, 0.19)), 0.1, 0.01);
}

TEST(ArmChecker, ConservativeOnTheMapOfAShippedCapture) {
  NAOGRASP_REQUIRE_SHARED("clouds/mosd_learn43.pcd");
  const perception::Cloud cloud = perception::loadPcd(test::sharedDir() + "/clouds/mosd_learn43.pcd");
  // Place the camera 0.45 m above the torso origin and 0.1 m behind it, looking forward and down (optical
  // z forward), so the table lies in the arm's workspace.
  const Mat3 R_torso_optical = (Mat3() << 0, 0, 1, -1, 0, 0, 0, -1, 0).finished();
  const Mat3 R = Eigen::AngleAxisd(0.9, Vec3::UnitY()).toRotationMatrix() * R_torso_optical;
  const Vec3 t(-0.15, -0.05, 0.55);
  std::vector<Vec3> pts;
  for (const auto& p : cloud.xyz)
    if (p.finite()) pts.push_back(R * p.vec() + t);
  auto map = std::make_shared<OccupancyMap>();
  map->insertScan(pts, t);
  const ArmModel arm = ArmModel::nao(Side::kRight, 5);
  const Checkers c = makeCheckers(arm, defaultArmCollisionConfig(Side::kRight), map);
  Rng rng(31);
  int exact_hits = 0, fast_only = 0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const JointVector q = randomState(arm, rng);
    const bool f = c.fast->isValid(q), e = c.exact->isValid(q);
    ASSERT_TRUE(!f || e) << q.transpose();
    exact_hits += !e;
    fast_only += (f != e);
  }
  std::printf("[ info ] capture map, %d states: FCL collisions %d, fast-only collisions %d\n", n, exact_hits, fast_only);
  EXPECT_GT(exact_hits, 0);
}

}  // namespace
}  // namespace naograsp::mapping
