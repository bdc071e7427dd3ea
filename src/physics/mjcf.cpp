#include "mjcf.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "naograsp/grasp/hand_model.hpp"
#include "naograsp/kinematics/dynamics.hpp"

namespace naograsp::physics::detail {

namespace {

// ---- Numbers of ../shared/nao/nao_V50.urdf the arm model (kinematics) does not carry ------------------------
// The digits (as grasp/hand_model.cpp cites them): every finger and thumb joint is continuous about its z axis
// and <mimic joint="RHand" multiplier="0.999899" offset="0"/>; the non-proximal ones have
// <origin rpy="0 0 -0.999899" xyz="0.01436 0 0"/>. Proximal joints hang off r_wrist (wrist link frame):
//   RFinger11: rpy="1.8862 0.976662 0.264067"    xyz="0.06907 0.01157 -0.00304"
//   RFinger21: rpy="1.25539 0.976662 -0.264067"  xyz="0.06907 -0.01157 -0.00304"
//   RThumb1:   rpy="-1.5708 0.0472984 -3.26826e-08" xyz="0.04895 0 -0.02638"
// (the left hand's are the same). MuJoCo 2.2.2 drops <mimic>: the coupling is an <equality><joint>.
constexpr double kMimicMultiplier = 0.999899;
constexpr double kPhalanxM = 0.01436;
constexpr double kPhalanxYawRad = -0.999899;
struct DigitBase {
  const char* name;  // R/L prefix added
  double x, y, z, roll, pitch, yaw;
  int joints;
};
constexpr DigitBase kDigits[3] = {{"Finger1", 0.06907, 0.01157, -0.00304, 1.8862, 0.976662, 0.264067, 3},
                                  {"Finger2", 0.06907, -0.01157, -0.00304, 1.25539, 0.976662, -0.264067, 3},
                                  {"Thumb", 0.04895, 0.0, -0.02638, -1.5708, 0.0472984, -3.26826e-08, 2}};
// The URDF's placeholder mass of r_gripper and every digit link (2e-6 kg, ixx = iyy = izz = 1.1e-9), kept: the
// arm's mass properties stay the URDF's (the static cross-check). Their joints get a small armature so that
// the equality-coupled digits are not a stiff, near-massless system (numerics, not a NAO figure).
constexpr double kDigitMass = 2e-6;
constexpr double kDigitInertia = 1.1e-9;
constexpr double kDigitArmature = 1e-5;
// RHand: <limit effort="0.292" lower="0" upper="1.0" velocity="8.33"/>.
constexpr double kHandEffort = 0.292;
constexpr double kHandVelocity = 8.33;

// ---- Servo gains (stated, chosen, not measured on a NAO) ---------------------------------------------------
// NAOqi's stiffness 1.0 lets a joint's motor board use the motor's full torque to hold the commanded angle.
// Modelled as a position servo whose force saturates at the URDF effort (MuJoCo 2.2.2 imports no effort) for
// an error of kFullTorqueErrorRad: kp = effort / 1 deg. kv = critical damping 2 sqrt(kp M_ii) at the start pose
// (set by the rehearsal from MuJoCo's joint-space inertia). The motor's back-EMF as joint damping: the DC
// motor's linear torque-speed line with the URDF effort as stall torque and the URDF velocity limit as no-load
// speed, damping = effort / velocity limit (so no joint outruns its limit at full torque).
constexpr double kFullTorqueErrorRad = 1.0 * kPi / 180.0;
// The hand joint (0..1): full torque at an error of 0.1 (a tenth of its range).
constexpr double kHandFullTorqueError = 0.1;

// Friction (MuJoCo takes the larger of two geoms' coefficients): the digits 0.8 (NAO's fingers are plastic;
// no measured figure found: stated), the object and the table 0.5; torsional 0.005, rolling 1e-4.
constexpr const char* kDigitFriction = "0.8 0.005 0.0001";
constexpr const char* kWorldFriction = "0.5 0.005 0.0001";

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.10g", std::abs(v) < 1e-15 ? 0.0 : v);
  return buf;
}
std::string vec(const Vec3& v) { return num(v.x()) + " " + num(v.y()) + " " + num(v.z()); }
std::string quat(const Mat3& R) {
  const Eigen::Quaterniond q(R);
  return num(q.w()) + " " + num(q.x()) + " " + num(q.y()) + " " + num(q.z());
}
std::string fullInertia(const Mat3& I) {
  return num(I(0, 0)) + " " + num(I(1, 1)) + " " + num(I(2, 2)) + " " + num(I(0, 1)) + " " + num(I(0, 2)) + " " +
         num(I(1, 2));
}

void inertial(std::ostringstream& s, const kinematics::LinkInertia& l, const std::string& indent) {
  s << indent << "<inertial pos=\"" << vec(l.com_m) << "\" mass=\"" << num(l.mass_kg) << "\" fullinertia=\""
    << fullInertia(l.inertia_kgm2) << "\"/>\n";
}

// Robot geoms collide with the world and the object, never with each other (contype 2, conaffinity 9);
// world geoms (contype 1, conaffinity 2) with the robot and the object; the object (7, 7) with both. The
// table is two geoms: a plane under the object only (bit 4: several contact points for a standing object)
// and its finite solid, a box, for the robot only (bit 8): an infinite plane would stop an arm that passes
// beside the table below its top.
constexpr const char* kRobotBits = "contype=\"2\" conaffinity=\"9\"";
constexpr const char* kWorldBits = "contype=\"1\" conaffinity=\"2\"";
constexpr const char* kTablePlaneBits = "contype=\"4\" conaffinity=\"4\"";
constexpr const char* kTableBoxBits = "contype=\"8\" conaffinity=\"0\"";

void boxGeom(std::ostringstream& s, const std::string& name, const mapping::Box& b, const std::string& indent) {
  s << indent << "<geom name=\"" << name << "\" type=\"box\" pos=\"" << vec(b.T_torso_box.translation())
    << "\" quat=\"" << quat(b.T_torso_box.linear()) << "\" size=\"" << vec(b.half_extents) << "\" " << kWorldBits
    << " friction=\"" << kWorldFriction << "\"/>\n";
}

}  // namespace

std::vector<ServoGains> servoGains(kinematics::Side side) {
  const auto arm = kinematics::ArmModel::nao(side, 5);
  const JointVector effort = kinematics::effortLimits(arm);
  std::vector<ServoGains> g;
  for (int i = 0; i < 5; ++i)
    g.push_back({arm.jointNames()[std::size_t(i)], effort[i] / kFullTorqueErrorRad, 0.0, effort[i],
                 effort[i] / arm.velocityLimits()[i]});
  grasp::HandModel hand = grasp::HandModel::nao(side);
  g.push_back({hand.handJointName(), kHandEffort / kHandFullTorqueError, 0.0, kHandEffort, kHandEffort / kHandVelocity});
  return g;
}

std::vector<std::string> modelNotes() {
  return {"generated by naograsp from nao_V50.urdf's joints, limits, masses and inertias and the project's own "
          "geometry: capsules for the upper arm and forearm (the collision model's radii), the hand model's palm "
          "box and digit capsules (13.9 mm thick), no NAO meshes",
          "torso fixed (torso-frame rehearsal); gravity 9.81 m/s^2 along -z",
          "finger and thumb joints coupled to the hand joint by <equality><joint> (the URDF's mimic 0.999899 h)",
          "position servos: force = clamp(kp (q_ref - q) + kv (qd_ref - qd), +-URDF effort); kp = effort / 1 deg "
          "(stiffness 1.0: full torque for a 1 deg error), kv = 2 sqrt(kp M_ii) (critical damping at the start "
          "pose); hand: kp = 0.292 N m / 0.1; back-EMF as joint damping = effort / velocity limit",
          "friction: digits 0.8, object and table 0.5 (the larger of a pair applies), torsional 0.005, rolling "
          "1e-4; object contacts condim 4",
          "solver: timestep 1 ms, implicit integrator, elliptic friction cones, impratio 10, noslip_iterations 10 "
          "(against a grasped object creeping out of the grip); primitives only (no convex-hull meshes)",
          "the table top as a plane under the object at the run's table plane (MuJoCo's plane contacts give the object several "
          "points; a box-on-box table would too, a cylinder on a box one point), and the run's finite table solid as "
          "a box for the robot (an infinite plane would stop an arm passing beside the table below its top); "
          "obstacles as boxes of the map's occupied voxels above the table (scene.ply)"};
}

std::string makeMjcf(const SceneSpec& sc, const std::vector<ServoGains>& gains) {
  const auto arm = kinematics::ArmModel::nao(sc.side, 5);
  const auto& inertia = kinematics::armInertia(sc.side);
  const auto& names = arm.jointNames();
  const std::string p = sc.side == kinematics::Side::kRight ? "R" : "L";
  const grasp::HandModel hand = grasp::HandModel::nao(sc.side);
  const double digit_r = 0.5 * hand.digitThickness();
  std::ostringstream s;
  s << "<mujoco model=\"naograsp_rehearsal\">\n"
    << "  <compiler angle=\"radian\" coordinate=\"local\" inertiafromgeom=\"false\" boundmass=\"1e-7\" "
       "boundinertia=\"1e-12\"/>\n"
    << "  <option timestep=\"0.001\" gravity=\"0 0 -9.81\" integrator=\"implicit\" cone=\"elliptic\" "
       "impratio=\"10\" noslip_iterations=\"10\" iterations=\"100\" tolerance=\"1e-10\"/>\n"
    << "  <size njmax=\"2000\" nconmax=\"500\"/>\n"
    << "  <worldbody>\n";
  if (sc.has_table) {
    s << "    <geom name=\"table\" type=\"plane\" pos=\"" << vec(sc.T_torso_tabletop.translation()) << "\" quat=\""
      << quat(sc.T_torso_tabletop.linear()) << "\" size=\"" << num(sc.table_half_m.x()) << " "
      << num(sc.table_half_m.y()) << " 0.01\" " << kTablePlaneBits << " friction=\"" << kWorldFriction << "\"/>\n";
    const Vec3 box_centre = sc.T_torso_tabletop * Vec3(0.0, 0.0, -sc.table_half_m.z());
    s << "    <geom name=\"table_solid\" type=\"box\" pos=\"" << vec(box_centre) << "\" quat=\""
      << quat(sc.T_torso_tabletop.linear()) << "\" size=\"" << vec(sc.table_half_m) << "\" " << kTableBoxBits
      << " friction=\"" << kWorldFriction << "\"/>\n";
  }
  if (sc.has_body) {
    boxGeom(s, "torso", sc.torso, "    ");
    for (const auto& [name, sph] : {std::pair<const char*, const mapping::Sphere&>{"head", sc.head},
                                    {"other_shoulder", sc.other_shoulder}})
      s << "    <geom name=\"" << name << "\" type=\"sphere\" pos=\"" << vec(sph.center) << "\" size=\""
        << num(sph.radius) << "\" " << kWorldBits << "/>\n";
  }
  for (std::size_t i = 0; i < sc.obstacles.size(); ++i) boxGeom(s, "obstacle" + std::to_string(i), sc.obstacles[i], "    ");
  if (sc.has_object) {
    const auto& o = sc.object;
    s << "    <body name=\"object\" pos=\"" << vec(o.T_torso_object.translation()) << "\" quat=\""
      << quat(o.T_torso_object.linear()) << "\">\n"
      << "      <freejoint name=\"object_free\"/>\n";
    // Its inertia about the centre (uniform solid; the compiler takes no inertia from geoms here).
    Vec3 I;
    const double mass = o.mass_kg, a = o.size_m.x(), b = o.size_m.y(), c = o.size_m.z();
    if (o.cylinder) {
      const double r = 0.5 * a;
      I = Vec3(mass * (3 * r * r + c * c) / 12.0, mass * (3 * r * r + c * c) / 12.0, 0.5 * mass * r * r);
    } else {
      I = Vec3(mass * (b * b + c * c) / 12.0, mass * (a * a + c * c) / 12.0, mass * (a * a + b * b) / 12.0);
    }
    s << "      <inertial pos=\"0 0 0\" mass=\"" << num(mass) << "\" diaginertia=\"" << vec(I) << "\"/>\n";
    if (o.cylinder)
      s << "      <geom name=\"" << kObjectGeom << "\" type=\"cylinder\" size=\"" << num(0.5 * o.size_m.x()) << " "
        << num(0.5 * o.size_m.z()) << "\"";
    else
      s << "      <geom name=\"" << kObjectGeom << "\" type=\"box\" size=\"" << vec(0.5 * o.size_m) << "\"";
    s << " contype=\"7\" conaffinity=\"7\" condim=\"4\" friction=\""
      << kWorldFriction << "\"/>\n"
      << "    </body>\n";
  }

  // The arm: link frames as the URDF's (parallel to the torso at q = 0, origin at the joint), the joint
  // origins and axes of kinematics' URDF-convention chain (dynamics.cpp chainOf).
  const Vec3 origins[5] = {arm.shoulderPosition(), Vec3::Zero(), arm.elbowOffset(), Vec3::Zero(),
                           Vec3(arm.dimensions().lower_arm_length_m, 0.0, 0.0)};
  const Vec3 axes[5] = {Vec3::UnitY(), Vec3::UnitZ(), Vec3::UnitX(), Vec3::UnitZ(), Vec3::UnitX()};
  const char* bodies[5] = {"shoulder", "bicep", "elbow", "forearm", "wrist"};
  std::string indent = "    ";
  for (int i = 0; i < 5; ++i) {
    s << indent << "<body name=\"" << bodies[i] << "\" pos=\"" << vec(origins[i]) << "\">\n";
    inertial(s, inertia.links[std::size_t(i)], indent + "  ");
    s << indent << "  <joint name=\"" << names[std::size_t(i)] << "\" type=\"hinge\" axis=\"" << vec(axes[i])
      << "\" limited=\"true\" range=\"" << num(arm.lowerLimits()[i]) << " " << num(arm.upperLimits()[i])
      << "\" damping=\"" << num(gains[std::size_t(i)].damping) << "\"/>\n";
    if (i == 1)  // the upper arm capsule, shoulder to elbow
      s << indent << "  <geom name=\"arm_upper\" type=\"capsule\" fromto=\"0 0 0 " << vec(arm.elbowOffset())
        << "\" size=\"0.025\" " << kRobotBits << "/>\n";
    if (i == 3)  // the forearm capsule, elbow to wrist
      s << indent << "  <geom name=\"arm_forearm\" type=\"capsule\" fromto=\"0 0 0 " << num(origins[4].x())
        << " 0 0\" size=\"0.025\" " << kRobotBits << "/>\n";
    indent += "  ";
  }
  // In the wrist body: the palm (hand frame = wrist frame moved to the hand point), the hand joint's link and
  // the digits.
  const Vec3 hand_point = arm.handOffsetFromWrist();
  const mapping::Box& palm = hand.palm();
  s << indent << "<geom name=\"hand_palm\" type=\"box\" pos=\"" << vec(hand_point + palm.T_torso_box.translation())
    << "\" size=\"" << vec(palm.half_extents) << "\" " << kRobotBits << " friction=\"" << kDigitFriction << "\"/>\n";
  s << indent << "<site name=\"hand_point\" pos=\"" << vec(hand_point) << "\" size=\"0.002\"/>\n";
  s << indent << "<body name=\"gripper\" pos=\"" << vec(hand_point) << "\">\n"
    << indent << "  <inertial pos=\"0 0 0\" mass=\"" << num(kDigitMass) << "\" diaginertia=\"" << num(kDigitInertia)
    << " " << num(kDigitInertia) << " " << num(kDigitInertia) << "\"/>\n"
    << indent << "  <joint name=\"" << p << "Hand\" type=\"hinge\" axis=\"1 0 0\" limited=\"true\" range=\"0 1\" "
    << "armature=\"" << num(kDigitArmature) << "\" damping=\"" << num(gains[5].damping) << "\"/>\n"
    << indent << "</body>\n";
  if (sc.payload_at_hand_kg > 0.0)
    s << indent << "<body name=\"payload\" pos=\"" << vec(hand_point) << "\">\n"
      << indent << "  <inertial pos=\"0 0 0\" mass=\"" << num(sc.payload_at_hand_kg) << "\" diaginertia=\"1e-9 1e-9 1e-9\"/>\n"
      << indent << "</body>\n";
  std::vector<std::string> digit_joints;
  for (const auto& d : kDigits) {
    std::string in = indent;
    const int number = d.name[0] == 'T' ? 0 : d.name[6] - '0';
    for (int j = 0; j < d.joints; ++j) {
      const std::string jname = number == 0 ? p + "Thumb" + std::to_string(j + 1)
                                            : p + "Finger" + std::to_string(number) + std::to_string(j + 1);
      digit_joints.push_back(jname);
      if (j == 0)
        s << in << "<body name=\"" << jname << "_link\" pos=\"" << vec(Vec3(d.x, d.y, d.z)) << "\" quat=\""
          << quat(rotationFromRpy(d.roll, d.pitch, d.yaw)) << "\">\n";
      else
        s << in << "<body name=\"" << jname << "_link\" pos=\"" << num(kPhalanxM) << " 0 0\" quat=\""
          << quat(Eigen::AngleAxisd(kPhalanxYawRad, Vec3::UnitZ()).toRotationMatrix()) << "\">\n";
      s << in << "  <inertial pos=\"0 0 0\" mass=\"" << num(kDigitMass) << "\" diaginertia=\"" << num(kDigitInertia)
        << " " << num(kDigitInertia) << " " << num(kDigitInertia) << "\"/>\n"
        << in << "  <joint name=\"" << jname << "\" type=\"hinge\" axis=\"0 0 1\" limited=\"false\" armature=\""
        << num(kDigitArmature) << "\"/>\n"
        << in << "  <geom name=\"hand_" << jname << "\" type=\"capsule\" fromto=\"0 0 0 " << num(kPhalanxM)
        << " 0 0\" size=\"" << num(digit_r) << "\" " << kRobotBits << " friction=\"" << kDigitFriction << "\"/>\n";
      in += "  ";
    }
    for (int j = d.joints - 1; j >= 0; --j) {
      in.resize(in.size() - 2);
      s << in << "</body>\n";
    }
  }
  for (int i = 4; i >= 0; --i) {
    indent.resize(indent.size() - 2);
    s << indent << "</body>\n";
  }
  s << "  </worldbody>\n  <equality>\n";
  for (const auto& j : digit_joints)
    s << "    <joint joint1=\"" << j << "\" joint2=\"" << p << "Hand\" polycoef=\"0 " << num(kMimicMultiplier)
      << " 0 0 0\" solref=\"0.004 1\"/>\n";
  s << "  </equality>\n  <actuator>\n";
  for (const auto& g : gains)
    s << "    <general name=\"" << g.joint << "_servo\" joint=\"" << g.joint << "\" gaintype=\"fixed\" gainprm=\""
      << num(g.kp) << "\" biastype=\"affine\" biasprm=\"0 " << num(-g.kp) << " " << num(-g.kv)
      << "\" forcelimited=\"true\" forcerange=\"" << num(-g.range_Nm) << " " << num(g.range_Nm) << "\"/>\n";
  s << "  </actuator>\n</mujoco>\n";
  return s.str();
}

}  // namespace naograsp::physics::detail
