// Tests of `naograsp fk`, `naograsp ik` and `naograsp workspace` through the real program: JSON keys and
// values checked against the library and the paper's numbers, files written, and bad input rejected with a
// one-line message naming the option, exit status 2 and nothing written.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "test_support.hpp"

namespace naograsp::kinematics {
namespace {

using naograsp::test::runApp;
namespace fs = std::filesystem;

nlohmann::json parseOut(const naograsp::test::RunResult& r) {
  try {
    return nlohmann::json::parse(r.out);
  } catch (const std::exception& e) {
    ADD_FAILURE() << "stdout is not JSON: " << e.what() << "\n" << r.out;
    return {};
  }
}

JointVector jointsOf(const nlohmann::json& a) {
  JointVector q(static_cast<int>(a.size()));
  for (std::size_t i = 0; i < a.size(); ++i) q[static_cast<int>(i)] = a[i].get<double>();
  return q;
}

TEST(KinematicsCli, FkJsonMatchesTable22AndLibrary) {
  const auto r = runApp("fk --arm right --deg 45.89 -18.43 -0.61 13.24 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = parseOut(r);
  EXPECT_EQ(j["status"], "ok");
  ASSERT_EQ(j["position_m"].size(), 3u);
  ASSERT_EQ(j["rotation"].size(), 9u);
  ASSERT_EQ(j["joints_rad"].size(), 4u);
  EXPECT_NEAR(j["joints_rad"][0].get<double>(), degToRad(45.89), 1e-12);
  // Table 2.2 sample 2: (135.78, -155.84, -58.15) mm.
  EXPECT_NEAR(j["position_m"][0].get<double>(), 0.13578, 5e-5);
  EXPECT_NEAR(j["position_m"][1].get<double>(), -0.15584, 5e-5);
  EXPECT_NEAR(j["position_m"][2].get<double>(), -0.05815, 5e-5);
  Mat3 R;
  for (int i = 0; i < 9; ++i) R(i / 3, i % 3) = j["rotation"][i].get<double>();
  const Pose T = handPose(ArmModel::nao(Side::kRight, 4), jointsOf(j["joints_rad"]));
  EXPECT_LT((R - T.linear()).norm(), 1e-12);  // row-major order
  EXPECT_TRUE(j["links"].contains("elbow"));
}

TEST(KinematicsCli, FkLeftArmAndZeroPoseOutsideLimits) {
  const auto r = runApp("fk --arm left --deg 0 0 0 0 --no-limits --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = parseOut(r);
  EXPECT_NEAR(j["position_m"][0].get<double>(), 0.21870, 1e-12);
  EXPECT_NEAR(j["position_m"][1].get<double>(), 0.11300, 1e-12);
  EXPECT_NEAR(j["position_m"][2].get<double>(), 0.08769, 1e-12);
  EXPECT_FALSE(j["within_limits"].get<bool>());
}

TEST(KinematicsCli, IkPositionReachesTarget) {
  const auto r = runApp("ik --arm right --mm 135.78 -155.84 -58.15 --seed-deg 45 -18 0 13 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = parseOut(r);
  EXPECT_EQ(j["status"], "ok");
  ASSERT_GE(j["solutions"].size(), 1u);
  const ArmModel m = ArmModel::nao(Side::kRight, 4);
  const JointVector q = jointsOf(j["joints_rad"]);
  EXPECT_TRUE(m.withinLimits(q));
  EXPECT_LT((handPosition(m, q) - Vec3(0.13578, -0.15584, -0.05815)).norm(), 1e-9);
  for (const auto& s : j["solutions"]) {
    EXPECT_LT((handPosition(m, jointsOf(s["joints_rad"])) - Vec3(0.13578, -0.15584, -0.05815)).norm(), 1e-9);
    EXPECT_LT(s["position_error_m"].get<double>(), 1e-9);
  }
  // Seeded near the sample, the answer is near the sample (continuity).
  EXPECT_LT((q - JointVector(Eigen::Vector4d(degToRad(45.89), degToRad(-18.43), degToRad(-0.61), degToRad(13.24))))
                .cwiseAbs()
                .maxCoeff(),
            degToRad(1.0));
}

TEST(KinematicsCli, IkFullPoseRecoversFkJoints) {
  const ArmModel m = ArmModel::nao(Side::kRight, 5);
  JointVector q(5);
  q << 0.3, -0.4, 0.5, 0.6, 0.7;
  const Pose T = handPose(m, q);
  const Vec3 rpy = rpyFromRotation(T.linear());
  char args[400];
  std::snprintf(args, sizeof args, "ik --dof 5 --mm %.12f %.12f %.12f --rpy-deg %.12f %.12f %.12f --numerical --json",
                T.translation().x() * 1e3, T.translation().y() * 1e3, T.translation().z() * 1e3, radToDeg(rpy.x()),
                radToDeg(rpy.y()), radToDeg(rpy.z()));
  const auto r = runApp(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = parseOut(r);
  EXPECT_EQ(j["mode"], "pose");
  bool found = false;
  for (const auto& s : j["solutions"]) found = found || (jointsOf(s["joints_rad"]) - q).norm() < 1e-8;
  EXPECT_TRUE(found) << r.out;
  EXPECT_EQ(j["numerical"]["status"], "ok");
}

TEST(KinematicsCli, IkUnreachableGivesStatusAndExit2) {
  const auto r = runApp("ik --mm 900 0 0 --json");
  EXPECT_EQ(r.exit_code, 2);
  const auto j = parseOut(r);
  EXPECT_EQ(j["status"], "unreachable");
  EXPECT_TRUE(j["solutions"].empty());
  EXPECT_NE(r.err.find("unreachable"), std::string::npos);
}

TEST(KinematicsCli, WorkspaceWritesPcdAndPly) {
  const std::string dir = naograsp::test::makeTempDir("kin_cli_ws");
  const auto r = runApp("workspace --arm left --step-deg 20 --out '" + dir + "/w.pcd' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = parseOut(r);
  const std::size_t n = j["points"].get<std::size_t>();
  EXPECT_EQ(n, 13u * 6u * 13u * 6u);
  const std::string pcd = readFile(dir + "/w.pcd");
  EXPECT_NE(pcd.find("POINTS " + std::to_string(n) + "\n"), std::string::npos);
  // Left arm: every hand point has y >= -(elbow offset + hand reach) around the left shoulder at y = +98 mm.
  EXPECT_GT(j["bounds_max_m"][1].get<double>(), 0.098);
  const auto r2 = runApp("workspace --method geometric --spacing-mm 20 --out '" + dir + "/g.ply'");
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_EQ(readFile(dir + "/g.ply").rfind("ply\n", 0), 0u);
}

struct BadCase {
  const char* args;
  const char* needle;  // the option named in the message
};

TEST(KinematicsCli, BadInputIsOneLineNamingTheOptionExit2) {
  const std::string dir = naograsp::test::makeTempDir("kin_cli_bad");
  const std::string out = "'" + dir + "/w.pcd'";
  const BadCase cases[] = {
      {"fk --arm middle --deg 0 0 0 10", "--arm"},
      {"fk --deg 0 0 10", "--deg"},
      {"fk --deg 0 0 0 10 20 30", "--deg"},
      {"fk --deg 0 nan 0 10", "--deg"},
      {"fk --deg 0 0 0 100", "--deg"},
      {"fk --deg 0 abc 0 10", "--deg"},
      {"fk --deg 0 0 0 10 --bogus", "--bogus"},
      {"ik --mm 1 2", "--mm"},
      {"ik --mm 1 2 nan", "--mm"},
      {"ik --mm 1e9 0 0", "--mm"},
      {"ik --arm up --mm 100 -100 50", "--arm"},
      {"ik --mm 100 -100 50 --rpy-deg 1 2", "--rpy-deg"},
      {"ik --mm 100 -100 50 --seed-deg 0 0 0", "--seed-deg"},
      {"ik --mm 100 -100 50 --seed-deg 0 0 0 150", "--seed-deg"},
      {"ik --mm 100 -100 50 --dof 6", "--dof"},
  };
  for (const auto& c : cases) {
    const auto r = runApp(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << c.args << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << c.args << ": " << r.err;
    EXPECT_TRUE(r.out.empty()) << c.args << ": " << r.out;
  }
  const BadCase ws[] = {
      {"--out BAD", "--out"},                 // replaced below
      {"--step-deg 0 --out OUT", "--step-deg"},
      {"--method spiral --out OUT", "--method"},
      {"--spacing-mm -5 --method geometric --out OUT", "--spacing-mm"},
      {"--dof 7 --out OUT", "--dof"},
      {"--arm both --out OUT", "--arm"},
  };
  for (const auto& c : ws) {
    std::string a = std::string("workspace ") + c.args;
    a.replace(a.find(a.find("BAD") != std::string::npos ? "BAD" : "OUT"), 3,
              a.find("BAD") != std::string::npos ? "'" + dir + "/w.txt'" : out);
    const auto r = runApp(a);
    EXPECT_EQ(r.exit_code, 2) << a << "\n" << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << a << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << a << ": " << r.err;
  }
  // Unwritable destination: an I/O error, exit 2.
  const auto r = runApp("workspace --step-deg 30 --out '" + dir + "/no/such/dir/w.pcd'");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("no/such/dir"), std::string::npos) << r.err;
  // Nothing was written by any of the rejected runs.
  EXPECT_TRUE(fs::is_empty(dir)) << "files left in " << dir;
}

}  // namespace
}  // namespace naograsp::kinematics
