// `naograsp cloud --calib`: the target reported in the torso frame through a calibration file, checked
// against the simulator's truth; a broken calibration is rejected naming the field.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/types.hpp"
#include "test_support.hpp"

namespace naograsp {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

TEST(CloudCalibCli, TargetCentreInTheTorsoFrameMatchesTruth) {
  const std::string src = test::sourceDir();
  const std::string out = test::makeTempDir("cloud_calib");
  const auto r = test::runApp("cloud '" + src + "/clouds/grasp_clear.pcd' --target-hsv 0:10,100:255,50:255 --calib '" +
                              src + "/calib/calib.yaml' --out '" + out + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  json rep = json::parse(r.out);
  if (rep.is_array()) rep = rep.at(0);
  const json truth = json::parse(readFile(src + "/clouds/grasp_clear.truth.json"));
  Vec3 t = Vec3::Zero();
  for (const auto& o : truth["objects"])
    if (o["target"].get<bool>()) t = Vec3(o["center_torso_m"][0], o["center_torso_m"][1], o["center_torso_m"][2]);
  const auto c = rep["target"]["center_torso_m"];
  ASSERT_TRUE(c.is_array()) << rep.dump();
  EXPECT_LT((Vec3(c[0], c[1], c[2]) - t).norm(), 0.006) << rep["target"].dump();
  // The table normal points up in the torso frame.
  EXPECT_GT(rep["plane"]["normal_torso"][2].get<double>(), 0.999);
  fs::remove_all(out);
}

TEST(CloudCalibCli, BrokenCalibrationIsRejectedNamingTheField) {
  const std::string dir = test::makeTempDir("cloud_badcalib");
  writeFileAtomic(dir + "/c.yaml", "T_torso_camera: {scale: -1, translation_m: [0, 0, 0], "
                                   "rotation_quaternion_xyzw: [0, 0, 0, 1]}\n");
  const auto r = test::runApp("cloud '" + test::sourceDir() + "/clouds/grasp_clear.pcd' --calib '" + dir +
                              "/c.yaml' --out '" + dir + "/o'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("scale"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/o"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace naograsp
