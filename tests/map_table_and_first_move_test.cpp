// The map, the table and the first move as safe to send (issue #24): a map the configuration has emptied or hollowed is refused, the
// table is an obstacle whatever the map holds, the arm is cut out of the map only where the capture shows
// it, the first move without the current joints is slow enough from any pose, and calibrations no
// calibration made are marked unverified and checked for plausibility. Truth comes from the scenes' own
// YAML (the true solids) and from captures rendered here, never from the code under test.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/grasp/grasp_config.hpp"
#include "naograsp/grasp/trajectory.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/mapping/arm_collision.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/perception/simulate.hpp"
#include "naograsp/workflow/grasp_run.hpp"
#include "naograsp/workflow/scene_checks.hpp"
#include "sent_motion_truth.hpp"
#include "test_support.hpp"

namespace naograsp {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string repo(const std::string& rel) { return test::sourceDir() + "/" + rel; }
std::string q(const std::string& s) { return "'" + s + "'"; }

grasp::GraspConfig shippedConfig() {
  auto c = grasp::loadGraspConfig(repo("grasp/grasp.yaml"));
  c.planner.time_s = 600.0;  // only the iteration budget ends a search (sanitizer builds are slower)
  return c;
}
calibration::Similarity shippedCalib() { return calibration::loadCalibration(repo("calib/calib.yaml")); }

/// A solid of a scene YAML, read here with yaml-cpp (not the simulator's loader): axis-aligned boxes and
/// upright cylinders as their bounding boxes.
struct TrueSolid {
  std::string name, role;
  Vec3 center = Vec3::Zero(), size = Vec3::Zero();
  mapping::Box box() const {
    mapping::Box b;
    b.T_torso_box.translation() = center;
    b.half_extents = 0.5 * size;
    return b;
  }
};
std::vector<TrueSolid> trueSolids(const std::string& scene_yaml) {
  const YAML::Node root = YAML::LoadFile(scene_yaml);
  std::vector<TrueSolid> out;
  auto add = [&](const YAML::Node& n, const std::string& role) {
    TrueSolid s;
    s.name = n["name"].as<std::string>();
    s.role = role;
    const auto c = n["center_m"].as<std::vector<double>>();
    s.center = Vec3(c[0], c[1], c[2]);
    if (n["size_m"]) {
      const auto z = n["size_m"].as<std::vector<double>>();
      s.size = Vec3(z[0], z[1], z[2]);
    } else {
      const double r = n["radius_m"].as<double>();
      s.size = Vec3(2 * r, 2 * r, n["height_m"].as<double>());
    }
    out.push_back(s);
  };
  add(root["table"], "table");
  for (const auto& o : root["objects"]) add(o, "object");
  if (root["obstacles"])
    for (const auto& o : root["obstacles"]) add(o, "obstacle");
  return out;
}
const TrueSolid& solid(const std::vector<TrueSolid>& s, const std::string& name) {
  for (const auto& x : s)
    if (x.name == name) return x;
  throw std::runtime_error("no solid " + name);
}

/// The arm's axis (shoulder to hand point) against `box` over the whole sent motion.
double sentAxisClearance(const workflow::GraspRun& run, const mapping::Box& box, const kinematics::ArmModel& arm) {
  return test::sentAxisClearance(run, arm, box, 0.0, run.trajectory.duration(), 0, 2);
}

perception::Capture render(const std::string& scene_yaml, std::uint64_t seed) {
  Rng rng(seed);
  return perception::renderScene(perception::loadScene(scene_yaml), rng);
}

// ---- 1. Maps the configuration would empty or hollow ------------------------------------------------------

TEST(HollowMap, AThresholdOneCaptureCannotReachIsRefusedNamingTheKey) {
  auto c = shippedConfig();
  c.map.occupancy_threshold = 0.71;  // one capture raises a voxel to prob_hit = 0.7 at most
  const auto r = workflow::runGrasp(perception::loadPcd(repo("clouds/grasp_obstacle.pcd")), shippedCalib(), c);
  ASSERT_FALSE(r.ok()) << "a map with no occupied voxel was used";
  EXPECT_EQ(r.status(), Status::kInvalidInput);
  EXPECT_NE(r.message().find("occupancy_threshold = 0.71"), std::string::npos) << r.message();
  // The same arithmetic for the map command's several captures: three captures reach 0.93.
  EXPECT_FALSE(workflow::occupancyUnreachable(c.map, 3, "m").has_value());
  c.map.occupancy_threshold = 0.98;  // above clamp_max 0.971 whatever the number of captures
  const auto why = workflow::occupancyUnreachable(c.map, 50, "m");
  ASSERT_TRUE(why.has_value());
  EXPECT_NE(why->find("clamp_max"), std::string::npos) << *why;
}

TEST(HollowMap, AtTheReachableThresholdTheBlockIsAnObstacleOfTheSentMotion) {
  auto c = shippedConfig();
  c.map.occupancy_threshold = 0.7;  // exactly what one hit gives: still occupied
  const auto r = workflow::runGrasp(perception::loadPcd(repo("clouds/grasp_obstacle.pcd")), shippedCalib(), c);
  ASSERT_TRUE(r.ok()) << r.message();
  const auto arm = kinematics::ArmModel::nao(c.side, 4);
  const auto solids = trueSolids(repo("clouds/grasp_obstacle.yaml"));
  EXPECT_GT(sentAxisClearance(*r, solid(solids, "block").box(), arm), 0.01);
}

TEST(HollowMap, ARangeThatCutsOffTheSceneIsRefused) {
  auto c = shippedConfig();
  c.map.max_range_m = 0.3;  // the camera is about 0.73 m from the scene
  const auto r = workflow::runGrasp(perception::loadPcd(repo("clouds/grasp_obstacle.pcd")), shippedCalib(), c);
  ASSERT_FALSE(r.ok()) << "the map held no obstacle";
  EXPECT_EQ(r.status(), Status::kInvalidInput);
  EXPECT_NE(r.message().find("max_range_m = 0.3"), std::string::npos) << r.message();
  c.map.max_range_m = 0;  // no limit
  EXPECT_TRUE(workflow::runGrasp(perception::loadPcd(repo("clouds/grasp_obstacle.pcd")), shippedCalib(), c).ok());
}

TEST(HollowMap, AnExclusionMarginBeyondItsPurposeIsRefusedByItsRange) {
  const std::string dir = test::makeTempDir("excl");
  writeFileAtomic(dir + "/g.yaml", "exclude_margin_m: 0.5\n");
  try {
    grasp::loadGraspConfig(dir + "/g.yaml");
    ADD_FAILURE() << "exclude_margin_m 0.5 accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("exclude_margin_m"), std::string::npos) << e.what();
  }
}

TEST(HollowMap, ExclusionsThatWouldRemoveMostOfTheSceneAreRefused) {
  const auto c = shippedConfig();
  const auto cloud = perception::loadPcd(repo("clouds/grasp_obstacle.pcd"));
  auto target = workflow::perceiveTarget(cloud, shippedCalib(), c.perception);
  ASSERT_TRUE(target.ok());
  // A target box that swallows the whole scene above the table.
  target->box_torso.half_extents = Vec3(2, 2, 2);
  const auto m = workflow::buildObstacleMap(cloud, shippedCalib(), *target, c);
  // The table band is never the target's: what is left out is at most what stands on it.
  if (m.ok()) {
    EXPECT_LT(double(m->excluded), 0.5 * double(cloud.countFinite()));
    EXPECT_GT(m->points, 0u);
  } else {
    EXPECT_NE(m.message().find("leaves out"), std::string::npos) << m.message();
  }
  // Lift the band rule's protection by moving the table plane far below: then most points go, and that is refused.
  target->table.offset -= 1.0;
  const auto m2 = workflow::buildObstacleMap(cloud, shippedCalib(), *target, c);
  ASSERT_FALSE(m2.ok());
  EXPECT_NE(m2.message().find("more than 50 %"), std::string::npos) << m2.message();
}

// ---- The table --------------------------------------------------------------------------------------------

TEST(TableSolid, TheTableTopIsFoundWhereTheSceneHasIt) {
  const auto c = shippedConfig();
  const auto cloud = perception::loadPcd(repo("clouds/grasp_obstacle.pcd"));
  const auto target = workflow::perceiveTarget(cloud, shippedCalib(), c.perception);
  ASSERT_TRUE(target.ok());
  const auto& t = target->table;
  const TrueSolid table = solid(trueSolids(repo("clouds/grasp_obstacle.yaml")), "table");
  const double top = table.center.z() + 0.5 * table.size.z();
  EXPECT_LT(t.tilt_rad, 0.02);
  // The solid's top face at the true table top, inside the true table's extent (the camera sees part of it).
  const Vec3 top_centre = t.box.T_torso_box * Vec3(0, 0, t.box.half_extents.z());
  EXPECT_NEAR(top_centre.z(), top, 0.004);
  for (int sx : {-1, 1})
    for (int sy : {-1, 1}) {
      const Vec3 corner = t.box.T_torso_box * Vec3(sx * t.box.half_extents.x(), sy * t.box.half_extents.y(), 0);
      EXPECT_LE(std::abs(corner.x() - table.center.x()), 0.5 * table.size.x() + 0.01) << corner.transpose();
      EXPECT_LE(std::abs(corner.y() - table.center.y()), 0.5 * table.size.y() + 0.01) << corner.transpose();
    }
  EXPECT_GT(2 * t.box.half_extents.x(), 0.5 * table.size.x());
  EXPECT_GT(2 * t.box.half_extents.y(), 0.5 * table.size.y());
}

TEST(TableSolid, TheTableAroundTheTargetStaysAnObstacle) {
  // The capture rendered here (the bundled one's scene and seed) knows which pixel shows the table.
  const auto cap = render(repo("clouds/grasp_obstacle.yaml"), 12);
  auto c = shippedConfig();
  c.map.exclude_margin_m = 0.02;
  const auto T = shippedCalib();
  const auto target = workflow::perceiveTarget(cap.cloud, T, c.perception);
  ASSERT_TRUE(target.ok());
  const auto m = workflow::buildObstacleMap(cap.cloud, T, *target, c);
  ASSERT_TRUE(m.ok()) << m.message();
  int table_index = -1;
  const auto& objs = perception::loadScene(repo("clouds/grasp_obstacle.yaml")).objects;
  for (std::size_t i = 0; i < objs.size(); ++i)
    if (objs[i].role == "table") table_index = int(i);
  ASSERT_GE(table_index, 0);
  std::size_t near = 0, occupied = 0;
  for (std::size_t i = 0; i < cap.cloud.size(); ++i) {
    if (cap.object_of_pixel[i] != table_index || !cap.cloud.xyz[i].finite()) continue;
    const Vec3 p = T.apply(cap.cloud.xyz[i].vec());
    if (mapping::distancePointBox(p, target->box_torso) > 0.02) continue;
    ++near;
    if (m->map->isOccupied(p) || mapping::distancePointBox(p, target->table.box) <= 0.005) ++occupied;
  }
  ASSERT_GT(near, 50u) << "the table around the can should be visible";
  EXPECT_EQ(occupied, near) << "table points next to the target are neither in the map nor in the table solid";
  EXPECT_GT(m->table_points, 10000u);
}

TEST(TableSolid, AGraspBelowTheTableTopIsRefusedWhateverTheExclusion) {
  auto c = shippedConfig();
  c.map.exclude_margin_m = 0.02;
  c.grasp_offset_m = Vec3(0, 0, -0.04);  // the fingertips would end below the table top
  const auto r = workflow::runGrasp(perception::loadPcd(repo("clouds/grasp_clear.pcd")), shippedCalib(), c);
  if (r.ok()) {
    // Accepted only if no part of the hand's axis (wrist to fingertips) went below the true table top.
    const auto arm = kinematics::ArmModel::nao(c.side, 4);
    const TrueSolid table = solid(trueSolids(repo("clouds/grasp_clear.yaml")), "table");
    EXPECT_GT(sentAxisClearance(*r, table.box(), arm), c.collision.hand_radius_m);
  } else {
    EXPECT_EQ(r.status(), Status::kInvalidInput);
    EXPECT_NE(r.message().find("table"), std::string::npos) << r.message();
  }
}

// ---- 2. The capture-time arm pose --------------------------------------------------------------------------

/// Renders the arm's capsules (radii without the safety margin) into an organized capture: each pixel's
/// ray, marched in 1 mm steps, stops at the first capsule it enters if that is nearer than its point.
void renderArm(perception::Capture& cap, const Pose& T_torso_camera, const std::vector<mapping::Capsule>& caps) {
  const auto& K = cap.truth.camera;
  for (std::uint32_t v = 0; v < cap.cloud.height; ++v)
    for (std::uint32_t u = 0; u < cap.cloud.width; ++u) {
      const std::size_t i = std::size_t(v) * cap.cloud.width + u;
      const Vec3 dir_c = Vec3((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0).normalized();
      const double far = cap.cloud.xyz[i].finite() ? cap.cloud.xyz[i].vec().norm() : 3.0;
      const Vec3 o = T_torso_camera.translation(), d = T_torso_camera.linear() * dir_c;
      bool near_any = false;
      for (const auto& c : caps) {
        // Skip rays that pass far from the capsule.
        const Vec3 mid = 0.5 * (c.a + c.b);
        const double r = 0.5 * (c.b - c.a).norm() + c.radius;
        const double along = (mid - o).dot(d);
        if ((o + along * d - mid).norm() < r) near_any = true;
      }
      if (!near_any) continue;
      for (double s = 0.3; s < far; s += 0.001) {
        const Vec3 p = o + s * d;
        bool in = false;
        for (const auto& c : caps) in = in || mapping::distancePointSegment(p, c.a, c.b) <= c.radius;
        if (!in) continue;
        const Vec3 pc = dir_c * s;
        cap.cloud.xyz[i] = {float(pc.x()), float(pc.y()), float(pc.z())};
        break;
      }
    }
}

std::vector<mapping::Capsule> trueArm(const grasp::GraspConfig& c, const JointVector& q) {
  auto cc = c.collision;
  cc.safety_margin_m = 0;
  const auto arm = kinematics::ArmModel::nao(c.side, 4);
  const auto caps = mapping::armCapsules(arm, cc, q);
  return {caps.begin(), caps.end()};
}

TEST(CapturePose, TheArmIsCutOutOnlyWhereTheCaptureShowsIt) {
  const std::string yaml = repo("clouds/grasp_clear.yaml");
  const auto scene = perception::loadScene(yaml);
  auto c = shippedConfig();
  auto cap = render(yaml, 11);
  renderArm(cap, scene.T_torso_camera, trueArm(c, c.start_joints));
  const auto T = shippedCalib();
  auto target = workflow::perceiveTarget(cap.cloud, T, c.perception);
  ASSERT_TRUE(target.ok()) << target.message();
  // At the pose it was rendered at, the arm is seen and its points are left out.
  const auto seen = workflow::buildObstacleMap(cap.cloud, T, *target, c);
  ASSERT_TRUE(seen.ok()) << seen.message();
  EXPECT_TRUE(seen->arm.confirmed) << seen->arm.summary;
  EXPECT_GT(seen->excluded_arm, 200u);
  EXPECT_EQ(seen->arm_points_kept, 0u);
  // At another pose the capture contradicts the model: nothing is cut out.
  auto other = c;
  other.start_joints << degToRad(40), degToRad(-30), 0, degToRad(60);
  const auto unseen = workflow::buildObstacleMap(cap.cloud, T, *target, other);
  ASSERT_TRUE(unseen.ok()) << unseen.message();
  EXPECT_FALSE(unseen->arm.confirmed) << unseen->arm.summary;
  EXPECT_EQ(unseen->excluded_arm, 0u);
}

TEST(CapturePose, APostWhereTheAssumedPoseWouldPutTheHandStaysAnObstacle) {
  // The bundled clear scene plus a post standing where start_joints_deg puts the hand; the robot reports
  // another current pose and no capture pose.
  auto c = shippedConfig();
  const auto arm = kinematics::ArmModel::nao(c.side, 4);
  const Vec3 hand = kinematics::handPosition(arm, c.start_joints);
  std::string text = readFile(repo("clouds/grasp_clear.yaml"));
  const std::string dir = test::makeTempDir("post");
  std::ostringstream post;
  post << "obstacles:\n  - {name: post, shape: box, center_m: [" << hand.x() << ", " << hand.y() << ", "
       << (-0.02 + hand.z() + 0.03) / 2 << "], size_m: [0.03, 0.03, " << (hand.z() + 0.03 + 0.02)
       << "], rgb: [95, 100, 115]}\n";
  writeFileAtomic(dir + "/post.yaml", text + post.str());
  const auto cap = render(dir + "/post.yaml", 11);
  workflow::RobotState now;
  now.arm = JointVector(4);
  *now.arm << degToRad(60), degToRad(-20), 0, degToRad(40);
  const auto r = workflow::runGrasp(cap.cloud, shippedCalib(), c, now);
  const TrueSolid p = solid(trueSolids(dir + "/post.yaml"), "post");
  if (r.ok()) {
    EXPECT_GT(sentAxisClearance(*r, p.box(), arm), 0.01);
    EXPECT_FALSE(r->arm_evidence.confirmed);
  } else {
    EXPECT_EQ(r.status(), Status::kInvalidInput);
    EXPECT_NE(r.message().find("collision"), std::string::npos) << r.message();
  }
}

// ---- 3. The first move, 4. calibrations, through the command ---------------------------------------------

TEST(FirstMove, WithoutCurrentJointsTheFirstKeyAllowsAMoveFromAnyPoseWithinTheLimits) {
  const std::string out = test::makeTempDir("first") + "/run";
  const auto r = test::runApp("grasp " + q(repo("clouds/grasp_clear.pcd")) + " --calib " + q(repo("calib/calib.yaml")) +
                              " --out " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("not collision-checked"), std::string::npos) << r.out;
  const json traj = json::parse(readFile(out + "/trajectory.json"));
  const json report = json::parse(readFile(out + "/report.json"));
  EXPECT_FALSE(report["first_move"]["checked"].get<bool>());
  const auto c = grasp::defaultGraspConfig();
  const auto arm = kinematics::ArmModel::nao(c.side, 4);
  const double vf = report["trajectory"]["velocity_fraction"].get<double>();
  const auto names = traj["names"].get<std::vector<std::string>>();
  for (Eigen::Index i = 0; i < 4; ++i) {
    const double span = std::max(c.start_joints[i] - arm.lowerLimits()[i], arm.upperLimits()[i] - c.start_joints[i]);
    const double need = span / (vf * arm.velocityLimits()[i]);
    std::size_t k = 0;
    while (k < names.size() && names[k] != arm.jointNames()[std::size_t(i)]) ++k;
    ASSERT_LT(k, names.size());
    EXPECT_GE(traj["timeLists"][k][0].get<double>(), need - 1e-9) << names[k];
  }
  // With the current joints the first move is the checked one.
  const std::string out2 = test::makeTempDir("first2") + "/run";
  const auto r2 = test::runApp("grasp " + q(repo("clouds/grasp_clear.pcd")) + " --calib " + q(repo("calib/calib.yaml")) +
                               " --joints-deg 20 -60 0 50 --out " + q(out2));
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_TRUE(json::parse(readFile(out2 + "/report.json"))["first_move"]["checked"].get<bool>());
}

/// The shipped calibration's transform as a hand-written file (only T_torso_camera), moved or turned.
std::string handWritten(const std::string& dir, const std::string& name, const Vec3& extra_translation,
                        const Eigen::Quaterniond& extra_rotation) {
  const auto T = shippedCalib();
  const Eigen::Quaterniond qr = (extra_rotation * T.rotation).normalized();
  const Vec3 t = extra_rotation * T.translation + extra_translation;
  std::ostringstream s;
  s.precision(17);
  s << "T_torso_camera:\n  scale: " << T.scale << "\n  translation_m: [" << t.x() << ", " << t.y() << ", " << t.z()
    << "]\n  rotation_quaternion_xyzw: [" << qr.x() << ", " << qr.y() << ", " << qr.z() << ", " << qr.w() << "]\n";
  writeFileAtomic(dir + "/" + name, s.str());
  return dir + "/" + name;
}

TEST(Calibrations, OneNoCalibrationMadeIsUsedButMarkedUnverified) {
  const std::string dir = test::makeTempDir("handcal");
  const auto file = handWritten(dir, "tf.yaml", Vec3::Zero(), Eigen::Quaterniond::Identity());
  const auto r = test::runApp("grasp " + q(repo("clouds/grasp_clear.pcd")) + " --calib " + q(file) + " --out " +
                              q(dir + "/run"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("calibration unverified"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  const json report = json::parse(readFile(dir + "/run/report.json"));
  EXPECT_FALSE(report["calibration"]["verified"].get<bool>());
  // The shipped (accepted) calibration is verified and silent.
  const auto ok = test::runApp("cloud " + q(repo("clouds/grasp_clear.pcd")) + " --calib " + q(repo("calib/calib.yaml")));
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_EQ(ok.err.find("unverified"), std::string::npos) << ok.err;
  const auto cl = test::runApp("cloud " + q(repo("clouds/grasp_clear.pcd")) + " --calib " + q(file));
  EXPECT_EQ(cl.exit_code, 0) << cl.err;
  EXPECT_NE(cl.err.find("calibration unverified"), std::string::npos) << cl.err;
}

TEST(Calibrations, ImplausibleOnesAreRefusedNamingTheFile) {
  const std::string dir = test::makeTempDir("badcal");
  // Ten metres away.
  const auto far = handWritten(dir, "far.yaml", Vec3(10, 0, 0), Eigen::Quaterniond::Identity());
  auto r = test::runApp("grasp " + q(repo("clouds/grasp_clear.pcd")) + " --calib " + q(far) + " --out " +
                        q(dir + "/a"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("far.yaml"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/a"));
  // Turned 90 degrees about the torso's x axis: the table stands on its side.
  const auto tilted =
      handWritten(dir, "tilted.yaml", Vec3::Zero(), Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitX())));
  r = test::runApp("grasp " + q(repo("clouds/grasp_clear.pcd")) + " --calib " + q(tilted) + " --out " + q(dir + "/b"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("tilted"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("tilted.yaml: implausible"), std::string::npos) << r.err;
  // cloud --calib only reports the torso frame: it keeps going and says the calibration is implausible.
  const auto cl = test::runApp("cloud " + q(repo("clouds/grasp_clear.pcd")) + " --calib " + q(tilted) + " --json");
  ASSERT_EQ(cl.exit_code, 0) << cl.err;
  const json cj = json::parse(cl.out);
  const json& frame = cj.is_array() ? cj[0] : cj;
  EXPECT_FALSE(frame["calibration_plausible"].get<bool>()) << cl.out;
  EXPECT_NE(frame["calibration_problem"].get<std::string>().find("tilted"), std::string::npos);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;  // the refusal alone
  EXPECT_FALSE(fs::exists(dir + "/b"));
}

}  // namespace
}  // namespace naograsp
