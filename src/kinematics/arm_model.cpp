#include "naograsp/kinematics/arm_model.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "naograsp/core/error.hpp"
#include "naograsp/core/validate.hpp"

namespace naograsp::kinematics {

const char* toString(Side side) { return enumName(side); }

Side parseSide(const std::string& text, const std::string& what) {
  std::string t = text;
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  Side side = Side::kRight;
  if (tryParseEnum(t, side)) return side;
  throw ConfigError(what + ": unknown arm '" + printableLine(text, 80) + "' (must be " + enumChoices<Side>() + ")");
}

namespace {

Pose dhTransform(const DhRow& row, double q) {
  Pose T = Pose::Identity();
  T.rotate(Eigen::AngleAxisd(row.alpha_rad, Vec3::UnitX()));
  T.translate(Vec3(row.a_m, 0.0, 0.0));
  T.rotate(Eigen::AngleAxisd(q + row.theta_offset_rad, Vec3::UnitZ()));
  T.translate(Vec3(0.0, 0.0, row.d_m));
  return T;
}

}  // namespace

ArmModel ArmModel::nao(Side side, int dof) {
  if (dof != 4 && dof != 5)
    throw ConfigError("arm model: dof = " + std::to_string(dof) + " (must be 4 or 5)");
  ArmModel m;
  m.side_ = side;
  m.dof_ = dof;
  const ArmDimensions& d = m.dims_;
  const double s = side == Side::kRight ? 1.0 : -1.0;  // right: -y offsets, roll/yaw limits as documented
  const char p = side == Side::kRight ? 'R' : 'L';
  const std::array<const char*, 5> names = {"ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll", "WristYaw"};
  // Right-arm limits from the NAO documentation (deg; the URDF has the same values in rad); the left arm
  // mirrors roll and yaw joints.
  const std::array<double, 5> lo_r = {degToRad(-119.5), degToRad(-76.0), degToRad(-119.5), degToRad(2.0),
                                      degToRad(-104.5)};
  const std::array<double, 5> hi_r = {degToRad(119.5), degToRad(18.0), degToRad(119.5), degToRad(88.5),
                                      degToRad(104.5)};
  const std::array<double, 5> vel = {8.268, 7.194, 8.268, 7.194, 24.62};
  const std::array<bool, 5> mirrored = {false, true, true, true, true};
  m.lower_.resize(dof);
  m.upper_.resize(dof);
  m.velocity_.resize(dof);
  for (int i = 0; i < dof; ++i) {
    m.joint_names_.push_back(std::string(1, p) + names[i]);
    if (side == Side::kRight || !mirrored[i]) {
      m.lower_[i] = lo_r[i];
      m.upper_[i] = hi_r[i];
    } else {
      m.lower_[i] = -hi_r[i];
      m.upper_[i] = -lo_r[i];
    }
    m.velocity_[i] = vel[i];
  }
  m.T_torso_base_ = Pose::Identity();
  m.T_torso_base_.translate(Vec3(0.0, -s * d.shoulder_offset_y_m, d.shoulder_offset_z_m));
  // Modified D-H chain of ../shared/nao/README.md (verified against the URDF).
  m.dh_ = {DhRow{0.0, -kPi / 2, 0.0, 0.0}, DhRow{0.0, kPi / 2, 0.0, kPi / 2},
           DhRow{-s * d.elbow_offset_y_m, kPi / 2, d.upper_arm_length_m, 0.0}, DhRow{0.0, -kPi / 2, 0.0, 0.0}};
  if (dof == 5) m.dh_.push_back(DhRow{0.0, kPi / 2, 0.0, 0.0});
  for (DhRow& row : m.dh_) {
    row.cos_alpha = std::cos(row.alpha_rad);
    row.sin_alpha = std::sin(row.alpha_rad);
  }
  m.T_last_hand_ = Pose::Identity();
  if (dof == 5) m.T_last_hand_.rotate(Eigen::AngleAxisd(-kPi / 2, Vec3::UnitX()));
  m.T_last_hand_.rotate(Eigen::AngleAxisd(-kPi / 2, Vec3::UnitZ()));
  m.T_last_hand_.translate(Vec3(d.lower_arm_length_m + d.hand_offset_x_m, 0.0, -d.hand_offset_z_m));

  // Alignment of the D-H frames with the URDF-convention link frames (identity orientation at q = 0).
  Pose T = m.T_torso_base_;
  std::array<Pose, 5> dh_zero;
  for (int i = 0; i < dof; ++i) {
    T = T * dhTransform(m.dh_[i], 0.0);
    dh_zero[i] = T;
  }
  m.dh_to_link_[static_cast<int>(ArmLink::kShoulder)] = dh_zero[1].linear().transpose();
  m.dh_to_link_[static_cast<int>(ArmLink::kElbow)] = dh_zero[3].linear().transpose();
  m.dh_to_link_[static_cast<int>(ArmLink::kWrist)] = dh_zero[dof - 1].linear().transpose();
  m.dh_to_link_[static_cast<int>(ArmLink::kHand)] = Mat3::Identity();
  return m;
}

bool ArmModel::withinLimits(const JointVector& q, double tol_rad) const {
  if (q.size() != dof_) return false;
  for (int i = 0; i < dof_; ++i) {
    if (!std::isfinite(q[i]) || q[i] < lower_[i] - tol_rad || q[i] > upper_[i] + tol_rad) return false;
  }
  return true;
}

JointVector ArmModel::clampToLimits(const JointVector& q) const {
  JointVector out = q;
  for (int i = 0; i < dof_ && i < q.size(); ++i) out[i] = std::clamp(q[i], lower_[i], upper_[i]);
  return out;
}

Vec3 ArmModel::elbowOffset() const {
  const double s = side_ == Side::kRight ? 1.0 : -1.0;
  return Vec3(dims_.upper_arm_length_m, -s * dims_.elbow_offset_y_m, 0.0);
}

Vec3 ArmModel::handOffsetFromElbow() const {
  return Vec3(dims_.lower_arm_length_m + dims_.hand_offset_x_m, 0.0, -dims_.hand_offset_z_m);
}

Vec3 ArmModel::handOffsetFromWrist() const { return Vec3(dims_.hand_offset_x_m, 0.0, -dims_.hand_offset_z_m); }

double ArmModel::maxReach() const { return elbowOffset().norm() + handOffsetFromElbow().norm(); }

ArmData::ArmData(const ArmModel& model) : jacobian(6, model.dof()) {
  for (auto& T : T_torso_link) T = Pose::Identity();
  for (auto& T : T_torso_dh) T = Pose::Identity();
  jacobian.setZero();
}

}  // namespace naograsp::kinematics
