// Tests of the simulated Kinect and of the pipeline's accuracy on simulated scenes with known truth.
#include <gtest/gtest.h>

#include <cmath>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/core/yaml_util.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/perception/pipeline.hpp"
#include "naograsp/perception/simulate.hpp"
#include "test_support.hpp"

namespace naograsp::perception {
namespace {

std::string scenePath(const std::string& name) { return test::sourceDir() + "/clouds/" + name + ".yaml"; }

double angleDeg(const Vec3& a, const Vec3& b) {
  return radToDeg(std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)));
}

TEST(Simulate, CameraLooksAtItsTargetWithRightHandedOpticalFrame) {
  const Pose T = lookAtCamera(Vec3(0.8, -0.1, 0.4), Vec3(0.17, -0.1, -0.02));
  EXPECT_NEAR((T.linear().transpose() * T.linear() - Mat3::Identity()).norm(), 0, 1e-12);
  EXPECT_NEAR(T.linear().determinant(), 1.0, 1e-12);
  // The look-at point projects to the principal point; torso "up" is image "up" (negative y).
  const Vec3 p = T.inverse() * Vec3(0.17, -0.1, -0.02);
  EXPECT_NEAR(p.x(), 0, 1e-12);
  EXPECT_NEAR(p.y(), 0, 1e-12);
  EXPECT_GT(p.z(), 0);
  EXPECT_LT((T.inverse().linear() * Vec3::UnitZ()).y(), 0);
}

TEST(Simulate, NoiselessDepthsLieOnTheTrueSurfaces) {
  Scene s = loadScene(scenePath("clear"));
  s.camera.lateral_sigma_px = 0;
  s.camera.axial_sigma0_m = s.camera.axial_k = 0;
  s.camera.disparity_step_px = 0;
  Rng rng(1);
  const Capture cap = renderScene(s, rng);
  ASSERT_EQ(cap.cloud.width, 640u);
  ASSERT_EQ(cap.cloud.height, 480u);
  const Pose T = s.T_torso_camera;
  std::size_t table = 0, target = 0;
  for (std::size_t i = 0; i < cap.cloud.size(); ++i) {
    const int o = cap.object_of_pixel[i];
    if (o < 0) {
      ASSERT_FALSE(cap.cloud.xyz[i].finite());
      continue;
    }
    const Vec3 pt = T * cap.cloud.xyz[i].vec();  // torso frame
    const SceneObject& ob = s.objects[std::size_t(o)];
    const Vec3 local = ob.T_torso_object.inverse() * pt;
    // On the boundary of its box: inside (within 0.1 mm), and on at least one face.
    const Vec3 h = 0.5 * ob.size_m;
    ASSERT_TRUE((local.cwiseAbs() - h).maxCoeff() < 1e-4) << ob.name << " " << local.transpose();
    ASSERT_LT((local.cwiseAbs() - h).cwiseAbs().minCoeff(), 1e-4) << ob.name;
    (o == 0 ? table : target)++;
  }
  EXPECT_GT(table, 50000u);
  EXPECT_GT(target, 1000u);
  EXPECT_EQ(cap.truth.objects[1].visible_pixels, target);
}

TEST(Simulate, AxialNoiseGrowsWithDistanceAsModelled) {
  // A wall straight ahead at two distances: the spread of z matches sigma(z) = 1.2 mm + 1.9 mm (z-0.4)^2.
  for (double z : {0.8, 2.0}) {
    Scene s;
    s.name = "wall";
    s.camera.lateral_sigma_px = 0;
    s.camera.disparity_step_px = 0;
    SceneObject wall;
    wall.name = "wall";
    wall.role = "table";
    wall.size_m = Vec3(4, 4, 0.01);
    wall.T_torso_object.translation() = Vec3(0, 0, z + 0.005);
    s.objects.push_back(wall);  // camera at the origin looking along +z (identity pose)
    Rng rng(3);
    const Capture cap = renderScene(s, rng);
    double sum = 0, sum2 = 0;
    std::size_t n = 0;
    for (const Xyz& p : cap.cloud.xyz)
      if (p.finite()) sum += p.z, sum2 += double(p.z) * p.z, ++n;
    ASSERT_GT(n, 300000u);
    const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
    const double expect = 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4);
    EXPECT_NEAR(mean, z, 3e-4);
    EXPECT_NEAR(sd, expect, 0.1 * expect) << "z " << z;
  }
}

TEST(Simulate, RangeLimitsGiveNaN) {
  Scene s;
  s.name = "near";
  SceneObject wall;
  wall.name = "wall";
  wall.role = "table";
  wall.size_m = Vec3(4, 4, 0.01);
  wall.T_torso_object.translation() = Vec3(0, 0, 0.3);
  s.objects.push_back(wall);
  Rng rng(1);
  EXPECT_EQ(renderScene(s, rng).cloud.countFinite(), 0u);
}

TEST(Simulate, SameSeedSameCaptureOtherSeedOther) {
  const Scene s = loadScene(scenePath("obstacle"));
  Rng a(5), b(5), c(6);
  const std::string pa = encodePcd(renderScene(s, a).cloud, PcdEncoding::kBinary);
  EXPECT_EQ(pa, encodePcd(renderScene(s, b).cloud, PcdEncoding::kBinary));
  EXPECT_NE(pa, encodePcd(renderScene(s, c).cloud, PcdEncoding::kBinary));
}

TEST(Simulate, SceneFilesAreStrict) {
  auto err = [](const std::string& yaml) {
    const std::string dir = test::makeTempDir("scene");
    const std::string p = dir + "/s.yaml";
    naograsp::writeFileAtomic(p, yaml);
    try {
      loadScene(p);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string cam = "camera: {T_torso_camera: {position_m: [1, 0, 0.5], look_at_m: [0, 0, 0]}}\n";
  const std::string table = "table: {name: t, center_m: [0, 0, 0], size_m: [1, 1, 0.1]}\n";
  EXPECT_NE(err("name: x\n" + cam + table + "colour: 3\n").find("colour"), std::string::npos);
  EXPECT_NE(err("name: x\n" + cam + "table: {name: t, center_m: [0, 0, 0], size_m: [1, -1, 0.1]}\n").find("size_m"),
            std::string::npos);
  EXPECT_NE(err("name: x\n" + cam + table + "objects:\n  - {name: a, shape: cone, center_m: [0,0,0]}\n").find("objects[0].shape"),
            std::string::npos);
  EXPECT_NE(err("name: x\n" + cam + table + "objects:\n  - {name: a, shape: sphere, center_m: [0,0,0], radius_m: 0.1, rgb: [0, 0, 300]}\n").find("rgb"),
            std::string::npos);
  EXPECT_NE(err("name: x\ncamera: {T_torso_camera: {position_m: [1, 0, 0.5]}}\n" + table).find("look_at_m"),
            std::string::npos);
  EXPECT_EQ(err("name: x\n" + cam + table), "no error");
}

struct SceneCase {
  const char* scene;
  std::uint64_t seed;
};

class SimulatedAccuracy : public ::testing::TestWithParam<SceneCase> {};

TEST_P(SimulatedAccuracy, TargetCentreWithin5mmAndPlaneNormalWithinHalfDegree) {
  const Scene s = loadScene(scenePath(GetParam().scene));
  PerceptionConfig cfg;
  cfg.color.mode = perception::ColorMode::kRange;
  cfg.color.range = parseHsvRange("170:10,100:255,50:255", "test");
  for (std::uint64_t seed = GetParam().seed; seed < GetParam().seed + 3; ++seed) {
    Rng rng(seed);
    const Capture cap = renderScene(s, rng);
    const auto r = runPipeline(cap.cloud, cfg);
    ASSERT_TRUE(r.ok()) << r.message();
    const ObjectTruth& t = cap.truth.objects[std::size_t(cap.truth.targetIndex())];
    const double err = (r->target.center - t.center_camera).norm();
    EXPECT_LT(err, 0.005) << GetParam().scene << " seed " << seed << ": centre " << r->target.center.transpose()
                          << " truth " << t.center_camera.transpose();
    EXPECT_LT(angleDeg(r->plane.normal, cap.truth.table_normal_camera), 0.5);
    EXPECT_NEAR(r->plane.d, cap.truth.table_d, 0.003);
    // Target points are the target's own pixels (the renderer knows which object each pixel shows).
    std::size_t own = 0;
    for (int i : r->target.indices) own += cap.object_of_pixel[std::size_t(i)] == cap.truth.targetIndex() ? 1 : 0;
    EXPECT_GT(double(own), 0.98 * double(r->target.indices.size()));
    EXPECT_GT(double(r->target.indices.size()), 0.8 * double(t.visible_pixels));
  }
}

INSTANTIATE_TEST_SUITE_P(Scenes, SimulatedAccuracy,
                         ::testing::Values(SceneCase{"clear", 100}, SceneCase{"obstacle", 200},
                                           SceneCase{"cluttered", 300}),
                         [](const auto& info) { return std::string(info.param.scene); });

TEST(SimulatedAccuracy, AutomaticHsvFindsTheRedTargetInTheClearScene) {
  const Scene s = loadScene(scenePath("clear"));
  Rng rng(9);
  const Capture cap = renderScene(s, rng);
  const auto r = runPipeline(cap.cloud, PerceptionConfig{});
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_TRUE(r->hsv.contains(0, 200, 150) || r->hsv.contains(178, 200, 150)) << r->hsv.toString();
  const ObjectTruth& t = cap.truth.objects[std::size_t(cap.truth.targetIndex())];
  EXPECT_LT((r->target.center - t.center_camera).norm(), 0.005);
}

TEST(SimulatedAccuracy, NoTargetOfTheAskedColourIsAnExpectedFailure) {
  const Scene s = loadScene(scenePath("clear"));
  Rng rng(2);
  const Capture cap = renderScene(s, rng);
  PerceptionConfig cfg;
  cfg.color.mode = perception::ColorMode::kRange;
  cfg.color.range = parseHsvRange("50:70,100:255,50:255", "test");  // green: nothing is green
  const auto r = runPipeline(cap.cloud, cfg);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("stage color"), std::string::npos) << r.message();
}

}  // namespace
}  // namespace naograsp::perception
