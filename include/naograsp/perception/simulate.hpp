#pragma once
/// \file A simulated Kinect v1: ray-casts a scene of boxes, cylinders and spheres (table, objects,
/// obstacles, given in the robot torso frame) into an organized 640x480 XYZRGBA cloud in the camera optical
/// frame, with Kinect v1 intrinsics, range limits, distance-dependent axial noise (Nguyen, Izadi & Lovell,
/// "Modeling Kinect sensor noise for improved 3D reconstruction and tracking", 3DIMPVT 2012), lateral
/// noise, disparity quantisation and seeded randomness; plus the ground truth of every object.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "naograsp/core/enum_names.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/core/types.hpp"
#include "naograsp/perception/cloud.hpp"

namespace naograsp::perception {

/// Primitive shapes.
enum class Shape { kBox, kCylinder, kSphere };
inline constexpr EnumName<Shape> kShapeNames[] = {{Shape::kBox, "box"}, {Shape::kCylinder, "cylinder"}, {Shape::kSphere, "sphere"}};
constexpr const auto& enumNames(Shape) { return kShapeNames; }
/// "box", "cylinder", "sphere".
const char* toString(Shape s);

/// One solid in the scene.
struct SceneObject {
  std::string name;
  std::string role = "object";   ///< "table", "object" or "obstacle".
  Shape shape = Shape::kBox;
  Pose T_torso_object = Pose::Identity();  ///< Centre and orientation (cylinder axis = local z).
  Vec3 size_m = Vec3(0.05, 0.05, 0.05);    ///< Full extents along local x, y, z (cylinder/sphere: diameter, diameter, height/diameter).
  std::array<std::uint8_t, 3> rgb{200, 30, 30};
  bool target = false;                     ///< The object to grasp.
};

/// The sensor: Kinect v1 defaults.
struct KinectModel {
  int width = 640, height = 480;
  double fx = 525, fy = 525, cx = 319.5, cy = 239.5;
  double min_range_m = 0.5, max_range_m = 4.0;
  double axial_sigma0_m = 0.0012;   ///< sigma_z = sigma0 + k (z - z0)^2 (Nguyen et al. 2012).
  double axial_k = 0.0019;          ///< m^-1 ... (coefficient of (z - 0.4 m)^2).
  double axial_z0_m = 0.4;
  double lateral_sigma_px = 0.4;    ///< Ray jitter (pixels).
  double baseline_m = 0.075;        ///< IR projector-camera baseline, for disparity quantisation.
  double disparity_step_px = 0.125; ///< 1/8 pixel sub-pixel disparity; 0 disables quantisation.
  double color_sigma = 3.0;         ///< Colour noise (8-bit units).
};

/// A scene: objects in the torso frame and the camera pose (optical frame: x right, y down, z forward).
struct Scene {
  std::string name;
  Pose T_torso_camera = Pose::Identity();
  KinectModel camera;
  std::vector<SceneObject> objects;  ///< Table, objects and obstacles.
};

/// Loads a scene YAML (see clouds/README.md for the format); strict: unknown keys and bad values throw
/// ConfigError naming the file and key.
Scene loadScene(const std::string& path);

/// A camera pose looking from `position` at `look_at` (torso frame), image x to the right, y down
/// (torso z is up).
Pose lookAtCamera(const Vec3& position, const Vec3& look_at);

/// Ground truth of one object.
struct ObjectTruth {
  std::string name, role;
  Shape shape = Shape::kBox;
  bool target = false;
  Vec3 center_torso = Vec3::Zero(), center_camera = Vec3::Zero();
  Mat3 R_torso_object = Mat3::Identity(), R_camera_object = Mat3::Identity();
  Vec3 size_m = Vec3::Zero();
  std::size_t visible_pixels = 0;  ///< Pixels of the capture showing this object.
};

/// Ground truth of a capture.
struct SceneTruth {
  std::string scene;
  std::uint64_t seed = 0;
  Pose T_torso_camera = Pose::Identity();
  KinectModel camera;
  std::vector<ObjectTruth> objects;
  /// The table top plane in the camera frame, n.p + d = 0, normal toward the camera (d > 0).
  Vec3 table_normal_camera = Vec3::UnitZ();
  double table_d = 0;
  /// Index into objects of the target, or -1.
  int targetIndex() const;
};

/// A rendered capture.
struct Capture {
  Cloud cloud;                      ///< Organized, camera optical frame, NaN where nothing was hit.
  std::vector<int> object_of_pixel; ///< Index into scene.objects hit by each pixel, or -1.
  SceneTruth truth;
};

/// Renders `scene`. Deterministic for a given rng seed.
Capture renderScene(const Scene& scene, Rng& rng);

/// The truth as a JSON document (text).
std::string truthToJson(const SceneTruth& truth);

}  // namespace naograsp::perception
