#include "naograsp/grasp/hand_model.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace naograsp::grasp {

namespace {

// ---- Constants from ../shared/nao/nao_V50.urdf (NAO H25 V5, ros-naoqi/nao_robot's generated URDF) ----------
//
// Every finger and thumb joint is `type="continuous"`, `<axis xyz="0 0 1.0"/>` and
// `<mimic joint="RHand" multiplier="0.999899" offset="0"/>` (LHand for the left ones).
constexpr double kMimicMultiplier = 0.999899;
constexpr double kMimicOffsetRad = 0.0;
// The non-proximal joints RFinger12, RFinger13, RFinger22, RFinger23, RThumb2 (and the L ones) have
// `<origin rpy="0 0 -0.999899" xyz="0.01436 0 0"/>`: each phalanx is 14.36 mm long along its link's x, and the
// fixed yaw cancels the mimic angle at h = 1 (straight digit) and curls it by one radian per joint at h = 0.
constexpr double kPhalanxLengthM = 0.01436;
constexpr double kPhalanxYawRad = -0.999899;

// The proximal joints hang off r_wrist / l_wrist (origins in the wrist link frame). The left hand's numbers are
// the same as the right hand's, joint for joint.
struct UrdfOrigin {
  double x, y, z;           ///< <origin xyz> (m)
  double roll, pitch, yaw;  ///< <origin rpy> (rad)
};
// RFinger11 / LFinger11: <origin rpy="1.8862 0.976662 0.264067" xyz="0.06907 0.01157 -0.00304"/>
constexpr UrdfOrigin kFinger1Base{0.06907, 0.01157, -0.00304, 1.8862, 0.976662, 0.264067};
// RFinger21 / LFinger21: <origin rpy="1.25539 0.976662 -0.264067" xyz="0.06907 -0.01157 -0.00304"/>
constexpr UrdfOrigin kFinger2Base{0.06907, -0.01157, -0.00304, 1.25539, 0.976662, -0.264067};
// RThumb1 / LThumb1: <origin rpy="-1.5708 0.0472984 -3.26826e-08" xyz="0.04895 0 -0.02638"/>
constexpr UrdfOrigin kThumbBase{0.04895, 0.0, -0.02638, -1.5708, 0.0472984, -3.26826e-08};

// The hand link r_gripper: RHand's <origin xyz="0.05775 0 -0.01213"/> (LHand: -0.01231). The right hand's z is a
// digit swap of Aldebaran's HandOffsetZ = 12.31 mm (../shared/nao/README.md); the project's kinematics uses
// 12.31 mm for both hands (kinematics::ArmDimensions), and so does this model, so that its hand frame is the
// one FK places. The RHand joint's own rotation of r_gripper about x is left out (see the header).
const kinematics::ArmDimensions kArm{};

// Digit thickness (thumb and fingers alike), derived (see HandModel::digitThickness): the closest approach of
// the thumb's and the fingers' centre lines over h in [0, 1] is 13.94 mm, at h = 0 (RFinger11/21's proximal
// phalanx against RThumb2's); rounded down to 0.1 mm. Checked by HandModel.ThicknessIsTheClosedHandClearance.
constexpr double kDigitThicknessM = 0.0139;

Pose originPose(const UrdfOrigin& o) {
  Pose T = Pose::Identity();
  T.linear() = rotationFromRpy(o.roll, o.pitch, o.yaw);
  T.translation() = Vec3(o.x, o.y, o.z);
  return T;
}

Pose rotZ(double a) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix();
  return T;
}

Pose transX(double x) {
  Pose T = Pose::Identity();
  T.translation() = Vec3(x, 0.0, 0.0);
  return T;
}

int jointCount(Digit d) { return d == Digit::kThumb ? 2 : 3; }

double clampUnit(double h) { return std::isnan(h) ? 0.0 : std::clamp(h, 0.0, 1.0); }

}  // namespace

const char* toString(Digit d) { return enumName(d); }

int phalanxIndex(Digit d, int i) {
  assert(i >= 0 && i < jointCount(d));
  return static_cast<int>(d) * 3 + i;
}

std::vector<mapping::Box> boundingBoxes(const HandSolids& solids) {
  // One box per digit when its phalanges lie on one line (the open hand's straight digits), else one per
  // phalanx; the box's x along the line, its half extents (half length + radius, radius, radius).
  auto boxAlong = [](const Vec3& a, const Vec3& b, double r) {
    const Vec3 axis = b - a;
    const double len = axis.norm();
    mapping::Box box;
    Mat3 R = Mat3::Identity();
    if (len > 1e-12) {
      const Vec3 x = axis / len;
      const Vec3 helper = std::abs(x.z()) < 0.9 ? Vec3::UnitZ() : Vec3::UnitY();
      const Vec3 y = helper.cross(x).normalized();
      R.col(0) = x;
      R.col(1) = y;
      R.col(2) = x.cross(y);
    }
    box.T_torso_box = Pose::Identity();
    box.T_torso_box.linear() = R;
    box.T_torso_box.translation() = 0.5 * (a + b);
    box.half_extents = Vec3(0.5 * len + r, r, r);
    return box;
  };
  std::vector<mapping::Box> out;
  for (Digit d : {Digit::kFinger1, Digit::kFinger2, Digit::kThumb}) {
    const int n = jointCount(d);
    const auto& first = solids.phalanges[std::size_t(phalanxIndex(d, 0))];
    const auto& last = solids.phalanges[std::size_t(phalanxIndex(d, n - 1))];
    const Vec3 line = (last.b - first.a).normalized();
    bool straight = true;
    for (int i = 0; i < n; ++i) {
      const auto& c = solids.phalanges[std::size_t(phalanxIndex(d, i))];
      straight = straight && (c.b - c.a).normalized().dot(line) > std::cos(degToRad(1.0));
    }
    if (straight) {
      out.push_back(boxAlong(first.a, last.b, first.radius));
    } else {
      for (int i = 0; i < n; ++i) {
        const auto& c = solids.phalanges[std::size_t(phalanxIndex(d, i))];
        out.push_back(boxAlong(c.a, c.b, c.radius));
      }
    }
  }
  out.push_back(solids.palm);
  return out;
}

HandSolids placed(const HandSolids& solids, const Pose& T_torso_hand) {
  HandSolids out = solids;
  for (auto& c : out.phalanges) {
    c.a = T_torso_hand * c.a;
    c.b = T_torso_hand * c.b;
  }
  out.palm.T_torso_box = T_torso_hand * solids.palm.T_torso_box;
  return out;
}

HandModel HandModel::nao(kinematics::Side side) {
  HandModel m;
  m.side_ = side;
  const std::string p = side == kinematics::Side::kRight ? "R" : "L";
  m.names_ = {p + "Finger11", p + "Finger12", p + "Finger13", p + "Finger21",
              p + "Finger22", p + "Finger23", p + "Thumb1",   p + "Thumb2"};
  m.multiplier_ = kMimicMultiplier;
  m.offset_rad_ = kMimicOffsetRad;
  m.phalanx_m_ = kPhalanxLengthM;
  m.phalanx_yaw_rad_ = kPhalanxYawRad;
  m.thickness_m_ = kDigitThicknessM;

  // Wrist link -> hand link (r_gripper at RHand = 0): a translation by the hand point.
  Pose T_wrist_hand = Pose::Identity();
  T_wrist_hand.translation() = Vec3(kArm.hand_offset_x_m, 0.0, -kArm.hand_offset_z_m);
  const Pose T_hand_wrist = T_wrist_hand.inverse();
  m.T_hand_base_[0] = T_hand_wrist * originPose(kFinger1Base);
  m.T_hand_base_[1] = T_hand_wrist * originPose(kFinger2Base);
  m.T_hand_base_[2] = T_hand_wrist * originPose(kThumbBase);

  m.max_opening_m_ = m.opening(1.0);

  // The holding range's low end: the hand value where the pinch line turns horizontal (closingDirection's z
  // crosses 0). Scanned down from the open hand, then bisected.
  double hi = 1.0, lo = 1.0;
  for (int i = 1; i <= 1000; ++i) {
    lo = 1.0 - i * 1e-3;
    if (m.closingDirection(lo).z() <= 0.0) break;
    hi = lo;
  }
  assert(m.closingDirection(lo).z() <= 0.0 && m.closingDirection(hi).z() > 0.0);
  for (int i = 0; i < 100 && hi - lo > 1e-15; ++i) {
    const double mid = 0.5 * (lo + hi);
    (m.closingDirection(mid).z() > 0.0 ? hi : lo) = mid;
  }
  m.min_hold_h_ = hi;
  m.min_width_m_ = m.usableOpening(hi);
  assert(m.min_width_m_ > 0.0);

  // The palm: the body between the wrist centre and the digits' bases, padded by a digit radius except in front.
  const double r = 0.5 * kDigitThicknessM;
  const Vec3 f1 = m.T_hand_base_[0].translation(), f2 = m.T_hand_base_[1].translation();
  const Vec3 th = m.T_hand_base_[2].translation();
  const Vec3 lo_corner(-kArm.hand_offset_x_m, std::min(f1.y(), f2.y()) - r, th.z() - r);
  const Vec3 hi_corner(std::max(f1.x(), f2.x()), std::max(f1.y(), f2.y()) + r, std::max(f1.z(), f2.z()) + r);
  m.palm_.T_torso_box = Pose::Identity();
  m.palm_.T_torso_box.translation() = 0.5 * (lo_corner + hi_corner);
  m.palm_.half_extents = 0.5 * (hi_corner - lo_corner);
  return m;
}

const char* HandModel::handJointName() const { return side_ == kinematics::Side::kRight ? "RHand" : "LHand"; }

std::array<double, kNumHandJoints> HandModel::mimicJointAngles(double h) const {
  std::array<double, kNumHandJoints> q;
  q.fill(multiplier_ * clampUnit(h) + offset_rad_);
  return q;
}

DigitPoints HandModel::digitPoints(Digit d, double h) const {
  const double q = multiplier_ * clampUnit(h) + offset_rad_;
  const int n = jointCount(d);
  DigitPoints out;
  out.count = n + 1;
  // Proximal joint, then each further joint: origin (translation 14.36 mm along x, fixed yaw), mimic angle.
  Pose T = T_hand_base_[static_cast<int>(d)] * rotZ(q);
  out.points[0] = T.translation();
  const Pose step = transX(phalanx_m_) * rotZ(phalanx_yaw_rad_ + q);
  for (int i = 1; i < n; ++i) {
    T = T * step;
    out.points[i] = T.translation();
  }
  out.points[n] = T * Vec3(phalanx_m_, 0.0, 0.0);  // the tip: one phalanx beyond the distal joint
  return out;
}

Vec3 HandModel::tip(Digit d, double h) const { return digitPoints(d, h).tip(); }

Vec3 HandModel::fingertipMidpoint(double h) const {
  return 0.5 * (tip(Digit::kFinger1, h) + tip(Digit::kFinger2, h));
}

double HandModel::opening(double h) const { return (fingertipMidpoint(h) - tip(Digit::kThumb, h)).norm(); }

Vec3 HandModel::closingDirection(double h) const {
  return (fingertipMidpoint(h) - tip(Digit::kThumb, h)).normalized();
}

Vec3 HandModel::graspCenter(double h) const { return 0.5 * (fingertipMidpoint(h) + tip(Digit::kThumb, h)); }

std::optional<double> HandModel::closingFor(double width_m) const {
  if (!std::isfinite(width_m) || width_m < min_width_m_ || width_m > maxUsableOpening()) return std::nullopt;
  // usableOpening is increasing on [min_hold_h_, 1] (HandModel.OpeningIsMonotoneOverTheHoldingRange).
  double lo = min_hold_h_, hi = 1.0;
  if (width_m == maxUsableOpening()) return 1.0;
  if (width_m == min_width_m_) return lo;
  for (int i = 0; i < 200 && hi - lo > 1e-13; ++i) {
    const double mid = 0.5 * (lo + hi);
    (usableOpening(mid) < width_m ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

HandSolids HandModel::solidsAt(double h) const {
  HandSolids s;
  s.hand_value = clampUnit(h);
  const double r = 0.5 * thickness_m_;
  for (Digit d : {Digit::kFinger1, Digit::kFinger2, Digit::kThumb}) {
    const DigitPoints p = digitPoints(d, s.hand_value);
    for (int i = 0; i + 1 < p.count; ++i)
      s.phalanges[phalanxIndex(d, i)] = mapping::Capsule{p.points[i], p.points[i + 1], r};
  }
  s.palm = palm_;
  return s;
}

std::optional<HandSolids> HandModel::carrySolids(double width_m) const {
  const auto h = closingFor(width_m);
  if (!h) return std::nullopt;
  return solidsAt(*h);
}

}  // namespace naograsp::grasp
