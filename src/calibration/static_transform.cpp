#include "naograsp/calibration/static_transform.hpp"

#include <cmath>
#include <sstream>

#include "naograsp/core/error.hpp"
#include "naograsp/core/number_format.hpp"
#include "naograsp/core/validate.hpp"

namespace naograsp::calibration {

void checkFrameId(const std::string& name, const std::string& what) {
  auto letter = [](char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); };
  auto digit = [](char c) { return c >= '0' && c <= '9'; };
  bool ok = !name.empty() && name.size() <= 256 && letter(name.front()) && name.back() != '/';
  for (std::size_t i = 0; ok && i < name.size(); ++i) {
    const char c = name[i];
    ok = letter(c) || digit(c) || c == '_' || (c == '/' && name[i - 1] != '/');
  }
  if (!ok)
    throw ConfigError(what + ": '" + printableLine(name, 80) +
                      "' is not a ROS frame id (letters, digits, '_' and '/', starting with a letter, no empty part "
                      "between '/', at most 256 characters)");
}

StaticTransform staticTransformOf(const Similarity& T_parent_child, const std::string& parent_frame,
                                  const std::string& child_frame, double scale_std_dev) {
  checkFrameId(parent_frame, "parent frame");
  checkFrameId(child_frame, "child frame");
  if (parent_frame == child_frame)
    throw ConfigError("child frame: '" + child_frame + "' is the parent frame too (a transform joins two frames)");
  StaticTransform tf;
  tf.parent_frame = parent_frame;
  tf.child_frame = child_frame;
  tf.translation_m = T_parent_child.translation;
  tf.rotation = T_parent_child.rotation.normalized();
  if (tf.rotation.w() < 0) tf.rotation.coeffs() *= -1.0;  // the same rotation; one canonical sign
  tf.scale = T_parent_child.scale;
  const double off = std::abs(tf.scale - 1.0);
  if (!(off <= kRigidScaleTolerance)) {
    std::ostringstream w;
    w.precision(6);
    w << "the calibration's scale " << tf.scale << " is not 1 (beyond " << kRigidScaleTolerance
      << "): a rigid tf cannot carry it, so with this transform points land " << 1e3 * off
      << " mm off per metre from the camera (the calibration file keeps the scale)";
    if (scale_std_dev > 0)
      w << "; that is " << off / scale_std_dev << " standard deviations (" << scale_std_dev << ") of the fitted scale"
        << (off < 2 * scale_std_dev ? ", within its noise" : "");
    tf.warning = w.str();
  }
  return tf;
}

std::string staticTransformArgs(const StaticTransform& tf) {
  const Vec3& t = tf.translation_m;
  const Eigen::Quaterniond& q = tf.rotation;
  std::string s;
  for (const double v : {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()}) s += shortestNumber(v) + " ";
  return s + tf.parent_frame + " " + tf.child_frame;
}

std::string staticTransformYaml(const StaticTransform& tf, const std::string& source) {
  const Vec3& t = tf.translation_m;
  const Eigen::Quaterniond& q = tf.rotation;
  auto n = [](double v) { return shortestNumber(v); };
  std::ostringstream s;
  s << "# naograsp calibrate: " << tf.parent_frame << " <- " << tf.child_frame << " (T_torso_camera of "
    << printableLine(source, 200) << ") as a static tf2 transform\n"
    << "# (a tf2_msgs/msg/TFMessage: p_" << tf.parent_frame << " = R p_" << tf.child_frame << " + t, metres).\n";
  if (!tf.warning.empty()) s << "# WARNING: " << tf.warning << "\n";
  s << "# ROS 2: ros2 run tf2_ros static_transform_publisher --x " << n(t.x()) << " --y " << n(t.y()) << " --z "
    << n(t.z()) << " --qx " << n(q.x()) << " --qy " << n(q.y()) << " --qz " << n(q.z()) << " --qw " << n(q.w())
    << " --frame-id " << tf.parent_frame << " --child-frame-id " << tf.child_frame << "\n"
    << "# ROS 1: rosrun tf2_ros static_transform_publisher " << staticTransformArgs(tf) << "\n"
    << "# or: ros2 topic pub --once --qos-durability transient_local /tf_static tf2_msgs/msg/TFMessage \"$(cat FILE)\"\n";
  s << "transforms:\n- header:\n    stamp:\n      sec: 0\n      nanosec: 0\n    frame_id: " << tf.parent_frame
    << "\n  child_frame_id: " << tf.child_frame << "\n  transform:\n    translation:\n      x: " << n(t.x())
    << "\n      y: " << n(t.y()) << "\n      z: " << n(t.z()) << "\n    rotation:\n      x: " << n(q.x())
    << "\n      y: " << n(q.y()) << "\n      z: " << n(q.z()) << "\n      w: " << n(q.w()) << "\n";
  return s.str();
}

}  // namespace naograsp::calibration
