// A user's program: forward kinematics of the NAO arm, and the perception pipeline on a capture that went
// through a PCL cloud and back. Usage: naograsp_consumer CAPTURE.pcd TRUTH.json (the simulator's truth for
// the capture: the target's centre in the camera frame). Exit 0 when both agree with what is known independently of the library.
// yaml-cpp comes with naograsp::core (a public dependency); it reads the simulator's truth JSON here.
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <yaml-cpp/yaml.h>

#include <iostream>
#include <string>

#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/perception/pcl_convert.hpp"
#include "naograsp/perception/pipeline.hpp"

int main(int argc, char** argv) {
  using namespace naograsp;
  if (argc != 3) {
    std::cerr << "usage: naograsp_consumer CAPTURE.pcd TRUTH.json\n";
    return 2;
  }
  // FK at q = 0: the right arm straight ahead, so the hand point is the shoulder (0, -0.098, 0.100) plus the
  // documented link lengths 0.105 + 0.05595 + 0.05775 along x, the elbow offset 0.015 to the right and the
  // hand offset 0.01231 down.
  const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  kinematics::ArmData data(arm);
  kinematics::forwardKinematics(arm, JointVector::Zero(4), data);
  const Vec3 hand = data.T_torso_link[static_cast<int>(kinematics::ArmLink::kHand)].translation();
  const Vec3 expected_hand(0.105 + 0.05595 + 0.05775, -0.098 - 0.015, 0.100 - 0.01231);
  std::cout << "FK hand at q = 0: " << hand.transpose() << " m\n";
  if (!((hand - expected_hand).norm() < 1e-6)) {
    std::cerr << "FK: expected " << expected_hand.transpose() << "\n";
    return 1;
  }

  // The capture as a user holding PCL clouds has it, then the pipeline on it.
  const perception::Cloud capture = perception::loadPcd(argv[1]);
  const pcl::PointCloud<pcl::PointXYZRGB> pcl_cloud = perception::toPcl<pcl::PointXYZRGB>(capture);
  const perception::Cloud cloud = perception::fromPcl(pcl_cloud);
  const auto result = perception::runPipeline(cloud, perception::PerceptionConfig{});
  if (!result) {
    std::cerr << argv[1] << ": " << result.message() << "\n";
    return 1;
  }
  Vec3 truth = Vec3::Constant(1e9);
  for (const auto& object : YAML::LoadFile(argv[2])["objects"])
    if (object["target"].as<bool>())
      for (int i = 0; i < 3; ++i) truth[i] = object["center_camera_m"][i].as<double>();
  const Vec3 center = result->target.center;
  std::cout << "target centre (camera): " << center.transpose() << " m, " << result->target.indices.size()
            << " points, " << 1e3 * (center - truth).norm() << " mm from the truth\n";
  return (center - truth).norm() < 0.02 ? 0 : 1;
}
