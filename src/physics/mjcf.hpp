#pragma once
/// \file Internal to the physics module: the MJCF (MuJoCo's XML) of the NAO arm and a grasp scene, generated
/// from the project's own model (no NAO meshes: their licence forbids derivatives). See mjcf.cpp for every
/// number and where it comes from.

#include <string>
#include <vector>

#include "naograsp/core/types.hpp"
#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/mapping/geometry.hpp"

namespace naograsp::physics::detail {

/// The object the hand is to grasp: a free body of the perceived shape.
struct SceneObject {
  bool cylinder = false;              ///< Cylinder (axis = the object's z) or box.
  Pose T_torso_object = Pose::Identity();
  Vec3 size_m = Vec3::Zero();          ///< Full side lengths (a cylinder: diameter, diameter, height).
  double mass_kg = 0.05;
};

/// Everything the model holds besides the arm.
struct SceneSpec {
  kinematics::Side side = kinematics::Side::kRight;
  bool has_table = false;
  Pose T_torso_tabletop = Pose::Identity();  ///< On the table's top face, z = its normal (up).
  Vec3 table_half_m = Vec3::Zero();          ///< The table solid's half sizes (the robot's table box; the object stands on a plane).
  std::vector<mapping::Box> obstacles;       ///< Static boxes (map voxels, extra boxes).
  bool has_body = true;                      ///< Torso box, head and other shoulder spheres.
  mapping::Box torso;
  mapping::Sphere head, other_shoulder;
  bool has_object = false;
  SceneObject object;
  double payload_at_hand_kg = 0.0;           ///< A point mass welded at the hand point (the static cross-check).
};

/// The position servo of one actuated joint: force = clamp(kp (ctrl - q) - kv qd, -range, range), where the
/// rehearsal sets ctrl = q_ref + (kv / kp) qd_ref (a position and velocity servo).
struct ServoGains {
  std::string joint;
  double kp = 0.0, kv = 0.0, range_Nm = 0.0, damping = 0.0;
};

/// The servo gains of the arm joints (5), then the hand joint. kv is filled in by the caller from the
/// model's joint inertia (critical damping); the MJCF holds it too.
std::vector<ServoGains> servoGains(kinematics::Side side);

/// Geom name prefixes the rehearsal classifies contacts by.
inline constexpr const char* kArmGeomPrefix = "arm_";
inline constexpr const char* kHandGeomPrefix = "hand_";
inline constexpr const char* kObjectGeom = "object";

/// The MJCF text. `gains` (servoGains with kv set) become the actuators.
std::string makeMjcf(const SceneSpec& scene, const std::vector<ServoGains>& gains);

/// Solver and contact settings, stated in the report.
std::vector<std::string> modelNotes();

}  // namespace naograsp::physics::detail
