// Tests of the kinematics module: D-H forward kinematics against documented facts and the URDF, analytical,
// position-only and numerical IK as FK round trips, Jacobian vs finite differences, mirror symmetry,
// workspace sampling, the reachability map and its distance transform.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/kinematics/inverse.hpp"
#include "naograsp/kinematics/workspace.hpp"
#include "test_support.hpp"

#if NAOGRASP_HAVE_URDF
#include <urdf_parser/urdf_parser.h>
#endif

namespace naograsp::kinematics {
namespace {

JointVector randomInLimits(const ArmModel& m, Rng& rng) {
  JointVector q(m.dof());
  for (int i = 0; i < m.dof(); ++i) q[i] = rng.uniform(m.lowerLimits()[i], m.upperLimits()[i]);
  return q;
}

double rotationAngle(const Mat3& a, const Mat3& b) {
  return 2.0 * std::asin(std::min(1.0, (a - b).norm() / (2.0 * std::sqrt(2.0))));
}

JointVector deg(std::initializer_list<double> v) {
  JointVector q(static_cast<int>(v.size()));
  int i = 0;
  for (double d : v) q[i++] = degToRad(d);
  return q;
}

// Independent reference: the URDF form of the chain written from the documented lengths (README facts), not
// from the D-H rows under test.
Pose urdfFormRight(const JointVector& q) {
  auto T = [](double x, double y, double z) {
    Pose P = Pose::Identity();
    P.translation() = Vec3(x, y, z);
    return P;
  };
  auto R = [](const Vec3& axis, double a) {
    Pose P = Pose::Identity();
    P.linear() = Eigen::AngleAxisd(a, axis).toRotationMatrix();
    return P;
  };
  const double q5 = q.size() == 5 ? q[4] : 0.0;
  return T(0, -0.098, 0.100) * R(Vec3::UnitY(), q[0]) * R(Vec3::UnitZ(), q[1]) * T(0.105, -0.015, 0) *
         R(Vec3::UnitX(), q[2]) * R(Vec3::UnitZ(), q[3]) * T(0.05595, 0, 0) * R(Vec3::UnitX(), q5) *
         T(0.05775, 0, -0.01231);
}

struct Sample {
  double q_deg[4];
  double p_mm[3];
};
// The paper's Table 2.2 (as transcribed in ../shared/nao/README.md; values typed here, not computed).
const Sample kTable22[8] = {
    {{20.34, -60, -64.25, 0.00}, {79.49, -300.44, 64.83}},     {{45.89, -18.43, -0.61, 13.24}, {135.78, -155.84, -58.15}},
    {{-2.39, -1.85, -100.52, 2.09}, {217.50, -132.90, 107.25}}, {{-56.71, 10.00, 102.00, 41.25}, {41.30, -83.19, 301.15}},
    {{3.48, 3.94, 9.34, 9.24}, {215.41, -78.07, 77.70}},        {{100.52, -15.74, -45.78, 17.23}, {-69.69, -156.26, -96.07}},
    {{-95.27, -20.99, 33.26, 40.54}, {-48.29, -116.57, 294.27}}, {{3.06, 5.46, -59.04, 57.87}, {157.46, -58.39, 2.55}},
};

TEST(ArmModel, NamesLimitsAndMirroredLeftArm) {
  const ArmModel r = ArmModel::nao(Side::kRight, 5), l = ArmModel::nao(Side::kLeft, 5);
  EXPECT_EQ(r.jointNames()[0], "RShoulderPitch");
  EXPECT_EQ(l.jointNames()[4], "LWristYaw");
  EXPECT_NEAR(r.upperLimits()[1], 0.3142, 1e-4);   // documented right ShoulderRoll 18 deg
  EXPECT_NEAR(r.lowerLimits()[3], 0.0349, 1e-4);   // ElbowRoll 2 deg
  EXPECT_NEAR(r.upperLimits()[4], 1.8238, 1e-4);   // WristYaw 104.5 deg
  EXPECT_NEAR(r.velocityLimits()[4], 24.62, 1e-9);
  for (int i = 0; i < 5; ++i) {
    const bool mirrored = i != 0;
    EXPECT_DOUBLE_EQ(l.lowerLimits()[i], mirrored ? -r.upperLimits()[i] : r.lowerLimits()[i]) << i;
    EXPECT_DOUBLE_EQ(l.upperLimits()[i], mirrored ? -r.lowerLimits()[i] : r.upperLimits()[i]) << i;
  }
  EXPECT_THROW(ArmModel::nao(Side::kRight, 3), ConfigError);
  EXPECT_THROW(parseSide("middle"), ConfigError);
  EXPECT_EQ(parseSide("LEFT"), Side::kLeft);
  JointVector q = deg({0, 0, 0, 0, 0});
  EXPECT_FALSE(r.withinLimits(q));  // elbow roll 0 < 2 deg
  const JointVector c = r.clampToLimits(q);
  EXPECT_TRUE(r.withinLimits(c));
  EXPECT_DOUBLE_EQ(c[3], r.lowerLimits()[3]);
  q[0] = std::nan("");
  EXPECT_FALSE(r.withinLimits(q));  // NaN
  EXPECT_FALSE(r.withinLimits(deg({0, 0, 0, 10})));  // wrong size for the 5-DOF model
}

TEST(Forward, ZeroPoseHandPoint) {
  for (int dof : {4, 5}) {
    const Vec3 pr = handPosition(ArmModel::nao(Side::kRight, dof), JointVector::Zero(dof)) * 1000.0;
    const Vec3 pl = handPosition(ArmModel::nao(Side::kLeft, dof), JointVector::Zero(dof)) * 1000.0;
    EXPECT_LT((pr - Vec3(218.70, -113.00, 87.69)).norm(), 1e-9) << pr.transpose();
    EXPECT_LT((pl - Vec3(218.70, 113.00, 87.69)).norm(), 1e-9) << pl.transpose();
    EXPECT_LT(rotationAngle(handPose(ArmModel::nao(Side::kRight, dof), JointVector::Zero(dof)).linear(),
                            Mat3::Identity()),
              1e-12);
  }
}

TEST(Forward, Table22SamplesMatchThePaper) {
  const ArmModel m = ArmModel::nao(Side::kRight, 4);
  for (int s = 0; s < 8; ++s) {
    const auto& t = kTable22[s];
    const Vec3 p = handPosition(m, deg({t.q_deg[0], t.q_deg[1], t.q_deg[2], t.q_deg[3]})) * 1000.0;
    // The paper prints two decimals of mm and rounds its joint angles to 0.01 deg.
    EXPECT_LT((p - Vec3(t.p_mm[0], t.p_mm[1], t.p_mm[2])).norm(), 0.05) << "sample " << s + 1 << ": " << p.transpose();
  }
}

TEST(Forward, LinkFramesMatchUrdfFormChain) {
  Rng rng(11);
  const ArmModel m = ArmModel::nao(Side::kRight, 5);
  ArmData data(m);
  for (int k = 0; k < 10000; ++k) {
    JointVector q(5);
    for (int i = 0; i < 5; ++i) q[i] = rng.uniform(-kPi, kPi);  // also outside limits: the algebra must hold
    forwardKinematics(m, q, data);
    const Pose H = urdfFormRight(q);
    ASSERT_LT((data.T_torso_link[3].translation() - H.translation()).norm(), 1e-12);
    ASSERT_LT(rotationAngle(data.T_torso_link[3].linear(), H.linear()), 1e-12);
    // Shoulder at the documented offset; elbow 105/15 mm from it; wrist 55.95 mm along the elbow's x axis.
    ASSERT_LT((data.T_torso_link[0].translation() - Vec3(0, -0.098, 0.1)).norm(), 1e-15);
    ASSERT_NEAR((data.T_torso_link[1].translation() - data.T_torso_link[0].translation()).norm(),
                std::hypot(0.105, 0.015), 1e-12);
    ASSERT_LT((data.T_torso_link[2].translation() - data.T_torso_link[1].translation() -
               0.05595 * data.T_torso_link[1].linear().col(0)).norm(), 1e-12);
    ASSERT_LT(rotationAngle(data.T_torso_link[2].linear(), H.linear()), 1e-12);  // hand frame = wrist frame
  }
}

TEST(Forward, JacobianMatchesFiniteDifferences) {
  Rng rng(5);
  for (int dof : {4, 5}) {
    const ArmModel m = ArmModel::nao(Side::kLeft, dof);
    for (int k = 0; k < 500; ++k) {
      const JointVector q = randomInLimits(m, rng);
      const ArmJacobian J = computeJacobian(m, q);
      const double h = 1e-6;
      for (int i = 0; i < dof; ++i) {
        JointVector qp = q, qm = q;
        qp[i] += h;
        qm[i] -= h;
        const Pose Tp = handPose(m, qp), Tm = handPose(m, qm);
        const Vec3 dv = (Tp.translation() - Tm.translation()) / (2 * h);
        const Eigen::AngleAxisd aa(Tp.linear() * Tm.linear().transpose());
        const Vec3 dw = aa.axis() * aa.angle() / (2 * h);
        ASSERT_LT((J.block<3, 1>(0, i) - dv).norm(), 1e-8) << "dof " << dof << " joint " << i;
        ASSERT_LT((J.block<3, 1>(3, i) - dw).norm(), 1e-8) << "dof " << dof << " joint " << i;
      }
    }
  }
}

TEST(Forward, LeftArmMirrorsRightArm) {
  Rng rng(9);
  const Mat3 D = Vec3(1, -1, 1).asDiagonal();
  for (int dof : {4, 5}) {
    const ArmModel r = ArmModel::nao(Side::kRight, dof), l = ArmModel::nao(Side::kLeft, dof);
    for (int k = 0; k < 10000; ++k) {
      const JointVector qr = randomInLimits(r, rng);
      JointVector ql = -qr;
      ql[0] = qr[0];  // pitch keeps its sign, roll and yaw joints flip
      ASSERT_TRUE(l.withinLimits(ql));
      const Pose Tr = handPose(r, qr), Tl = handPose(l, ql);
      ASSERT_LT((Tl.translation() - D * Tr.translation()).norm(), 1e-12);
      ASSERT_LT(rotationAngle(Tl.linear(), D * Tr.linear() * D), 1e-12);
    }
  }
}

#if NAOGRASP_HAVE_URDF
// The chain from ../shared/nao/nao_V50.urdf read with urdfdom: joint origins and axes composed from the torso
// to the hand link. The right hand's z offset is -0.01213 in the file, a digit swap of HandOffsetZ 12.31 mm
// (the left hand has -0.01231; see ../shared/nao/README.md), so it is replaced by -0.01231 here.
Pose urdfdomChain(const urdf::ModelInterface& model, const std::string& tip, const std::map<std::string, double>& q) {
  std::vector<urdf::JointConstSharedPtr> joints;
  for (auto link = model.getLink(tip); link && link->parent_joint; link = model.getLink(link->parent_joint->parent_link_name))
    joints.push_back(link->parent_joint);
  Pose T = Pose::Identity();
  for (auto it = joints.rbegin(); it != joints.rend(); ++it) {
    const urdf::Joint& j = **it;
    const urdf::Pose& o = j.parent_to_joint_origin_transform;
    Pose O = Pose::Identity();
    double x, y, z, w;
    o.rotation.getQuaternion(x, y, z, w);
    O.linear() = Eigen::Quaterniond(w, x, y, z).toRotationMatrix();
    Vec3 t(o.position.x, o.position.y, o.position.z);
    if (j.name == "RHand" && std::abs(t.z() + 0.01213) < 1e-9) t.z() = -0.01231;
    O.translation() = t;
    T = T * O;
    const auto qi = q.find(j.name);
    if (j.type == urdf::Joint::REVOLUTE && qi != q.end()) {
      const Vec3 axis(j.axis.x, j.axis.y, j.axis.z);
      Pose Rj = Pose::Identity();
      Rj.linear() = Eigen::AngleAxisd(qi->second, axis.normalized()).toRotationMatrix();
      T = T * Rj;
    }
  }
  return T;
}
#endif

TEST(Forward, AgreesWithUrdfViaUrdfdom) {
#if !NAOGRASP_HAVE_URDF
  GTEST_SKIP() << "urdfdom not found at configure time";
#else
  NAOGRASP_REQUIRE_SHARED("nao/nao_V50.urdf");
  const auto model = urdf::parseURDFFile(naograsp::test::sharedDir() + "/nao/nao_V50.urdf");
  ASSERT_TRUE(model) << "urdfdom could not parse the NAO URDF";
  Rng rng(2024);
  for (Side side : {Side::kRight, Side::kLeft}) {
    const ArmModel m = ArmModel::nao(side, 5);
    const std::string tip = side == Side::kRight ? "r_gripper" : "l_gripper";
    // The URDF limits agree with the model's.
    for (int i = 0; i < 5; ++i) {
      const auto j = model->getJoint(m.jointNames()[i]);
      ASSERT_TRUE(j && j->limits) << m.jointNames()[i];
      EXPECT_NEAR(j->limits->lower, m.lowerLimits()[i], 1e-5) << m.jointNames()[i];
      EXPECT_NEAR(j->limits->upper, m.upperLimits()[i], 1e-5) << m.jointNames()[i];
    }
    ArmData data(m);
    for (int k = 0; k < 10000; ++k) {
      const JointVector q = randomInLimits(m, rng);
      std::map<std::string, double> qm;
      for (int i = 0; i < 5; ++i) qm[m.jointNames()[i]] = q[i];
      const Pose U = urdfdomChain(*model, tip, qm);
      forwardKinematics(m, q, data);
      const Pose& H = data.T_torso_link[static_cast<int>(ArmLink::kHand)];
      ASSERT_LT((H.translation() - U.translation()).norm(), 1e-9) << toString(side) << " config " << k;
      ASSERT_LT(rotationAngle(H.linear(), U.linear()), 1e-9) << toString(side) << " config " << k;
    }
  }
#endif
}

TEST(PoseIk, Table22RoundTripsAndSample1IsSingularOutsideLimits) {
  const ArmModel m = ArmModel::nao(Side::kRight, 4);
  for (int s = 0; s < 8; ++s) {
    const auto& t = kTable22[s];
    const JointVector q = deg({t.q_deg[0], t.q_deg[1], t.q_deg[2], t.q_deg[3]});
    const Pose T = handPose(m, q);
    const PoseIkResult r = solvePoseIk(m, T);
    bool recovered = false;
    for (int i = 0; i < r.count; ++i) {
      const Pose T2 = handPose(m, r.solutions[i].q);
      ASSERT_LT((T2.translation() - T.translation()).norm(), 1e-9);
      ASSERT_LT(rotationAngle(T2.linear(), T.linear()), 1e-9);
      ASSERT_TRUE(r.solutions[i].q.allFinite());
      recovered = recovered || (r.solutions[i].q - q).norm() < 1e-9;
    }
    EXPECT_TRUE(recovered) << "sample " << s + 1;
    if (s == 0) {
      // Elbow roll 0: below the 2 deg limit and a stretched (singular) arm. The pose IK still recovers the
      // joints but reports them as outside the limits at a singularity.
      EXPECT_EQ(r.status, Status::kSingular) << r.message;
      EXPECT_EQ(r.validCount(), 0);
      EXPECT_NE(r.message.find("RElbowRoll"), std::string::npos) << r.message;
    } else {
      EXPECT_EQ(r.status, Status::kOk) << "sample " << s + 1 << ": " << r.message;
      EXPECT_TRUE(r.solutions[0].within_limits);
    }
  }
}

TEST(PositionIk, Table22Samples) {
  const ArmModel m = ArmModel::nao(Side::kRight, 4);
  for (int s = 0; s < 8; ++s) {
    const auto& t = kTable22[s];
    const JointVector q = deg({t.q_deg[0], t.q_deg[1], t.q_deg[2], t.q_deg[3]});
    const Vec3 p = handPosition(m, q);
    // A neutral seed: the solution need not equal the sample (one redundant degree), but must reach it.
    const auto r = solvePositionIk(m, p, (m.lowerLimits() + m.upperLimits()) / 2);
    ASSERT_TRUE(r.ok()) << "sample " << s + 1 << ": " << r.message();
    EXPECT_LT((handPosition(m, *r) - p).norm(), 1e-9);
    EXPECT_TRUE(m.withinLimits(*r));
    if (s > 0) {
      // Seeded with the sample itself, the nearest solution is the sample.
      const auto r2 = solvePositionIk(m, p, q);
      ASSERT_TRUE(r2.ok());
      EXPECT_LT((*r2 - q).norm(), 1e-9) << "sample " << s + 1;
    } else {
      // Sample 1's hand point is reachable within limits only with the elbow roll at (or just above) its
      // 2 deg limit and a different elbow yaw: with the arm straight the elbow yaw does not move the hand, so
      // the sample's own joints cannot be recovered from the position.
      const auto r2 = solvePositionIk(m, p, q);
      ASSERT_TRUE(r2.ok()) << r2.message();
      EXPECT_NEAR((*r2)[3], m.lowerLimits()[3], degToRad(0.5));
      EXPECT_GT(std::abs((*r2)[2] - q[2]), degToRad(5.0));
    }
  }
}

TEST(PoseIk, RandomRoundTrips) {
  Rng rng(42);
  for (int dof : {4, 5}) {
    for (Side side : {Side::kRight, Side::kLeft}) {
      const ArmModel m = ArmModel::nao(side, dof);
      const int n = side == Side::kRight ? 100000 : 20000;
      for (int k = 0; k < n; ++k) {
        const JointVector q = randomInLimits(m, rng);
        const Pose T = handPose(m, q);
        const PoseIkResult r = solvePoseIk(m, T);
        ASSERT_EQ(r.status, Status::kOk) << "dof " << dof << " q " << q.transpose() << ": " << r.message;
        bool recovered = false;
        for (int i = 0; i < r.count; ++i) {
          const IkSolution& s = r.solutions[i];
          ASSERT_TRUE(s.q.allFinite());
          const Pose T2 = handPose(m, s.q);
          ASSERT_LT((T2.translation() - T.translation()).norm(), 1e-9);
          ASSERT_LT(rotationAngle(T2.linear(), T.linear()), 1e-9);
          ASSERT_EQ(s.within_limits, m.withinLimits(s.q, 1e-9));
          if (s.within_limits) recovered = recovered || (s.q - q).norm() < 1e-7;
        }
        ASSERT_TRUE(recovered) << "dof " << dof << " q " << q.transpose();
      }
    }
  }
}

TEST(PoseIk, UnreachableAndUnattainableTargetsGiveStatusNotNan) {
  const ArmModel m4 = ArmModel::nao(Side::kRight, 4);
  Pose far = Pose::Identity();
  far.translation() = Vec3(1.0, 0.0, 0.0);
  const PoseIkResult r = solvePoseIk(m4, far);
  EXPECT_EQ(r.status, Status::kUnreachable);
  EXPECT_EQ(r.count, 0);
  EXPECT_FALSE(r.message.empty());
  // A reachable hand point with an orientation the 4-DOF arm cannot take (rolled about the forearm).
  Pose T = handPose(m4, deg({10, -20, 30, 40}));
  T.linear() = T.linear() * Eigen::AngleAxisd(0.5, Vec3::UnitX()).toRotationMatrix();
  const PoseIkResult r2 = solvePoseIk(m4, T);
  EXPECT_NE(r2.status, Status::kOk);
  EXPECT_EQ(r2.count, 0);
  // The same pose is reachable by the 5-DOF arm (wrist yaw 0.5 rad).
  const ArmModel m5 = ArmModel::nao(Side::kRight, 5);
  const PoseIkResult r3 = solvePoseIk(m5, handPose(m5, deg({10, -20, 30, 40, radToDeg(0.5)})));
  EXPECT_EQ(r3.status, Status::kOk);
  Pose nan_pose = Pose::Identity();
  nan_pose.translation() = Vec3(std::nan(""), 0, 0);
  EXPECT_EQ(solvePoseIk(m4, nan_pose).status, Status::kInvalidInput);
}

TEST(PositionIk, RandomRoundTripsFromRandomSeeds) {
  Rng rng(43);
  for (int dof : {4, 5}) {
    const ArmModel m = ArmModel::nao(dof == 4 ? Side::kRight : Side::kLeft, dof);
    const int n = dof == 4 ? 100000 : 20000;
    int farther = 0;
    for (int k = 0; k < n; ++k) {
      const JointVector q = randomInLimits(m, rng);
      const Vec3 p = handPosition(m, q);
      JointVector seed = randomInLimits(m, rng);
      if (dof == 5) seed[4] = q[4];  // the wrist yaw is kept from the seed
      const auto r = solvePositionIk(m, p, seed);
      ASSERT_TRUE(r.ok()) << "q " << q.transpose() << ": " << r.message();
      ASSERT_TRUE(m.withinLimits(*r));
      ASSERT_LT((handPosition(m, *r) - p).norm(), 1e-9);
      // The nearest solution is searched over sampled elbow yaws plus local refinement, so it is not
      // guaranteed global: count how often it is farther from the seed than the generating configuration.
      if ((*r - seed).squaredNorm() > (q - seed).squaredNorm() + 1e-9) ++farther;
    }
    std::printf("position IK (%d-DOF): %d of %d answers farther from the seed than the generating joints\n", dof,
                farther, n);
    EXPECT_LE(farther, n / 1000) << "nearest-to-seed search misses too often";
  }
}

TEST(PositionIk, SeededPathGivesContinuousJointMotion) {
  const ArmModel m = ArmModel::nao(Side::kRight, 4);
  const Vec3 a = handPosition(m, deg({30, -30, 20, 40})), b = handPosition(m, deg({-20, -10, -40, 60}));
  JointVector seed = deg({30, -30, 20, 40});
  double max_step = 0.0;
  for (int i = 1; i <= 200; ++i) {
    const Vec3 p = a + (b - a) * (i / 200.0);  // 200 points, about 1 mm apart
    const auto r = solvePositionIk(m, p, seed);
    ASSERT_TRUE(r.ok()) << i << ": " << r.message();
    max_step = std::max(max_step, (*r - seed).cwiseAbs().maxCoeff());
    seed = *r;
  }
  EXPECT_LT(max_step, degToRad(3.0));
}

TEST(PositionIk, FixedElbowYawAndBadInputs) {
  const ArmModel m = ArmModel::nao(Side::kRight, 4);
  const JointVector q = deg({10, -30, 50, 60});
  PositionIkOptions o;
  o.elbow_yaw_rad = q[2];
  const auto r = solvePositionIk(m, handPosition(m, q), JointVector::Zero(4), o);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_LT((*r - q).norm(), 1e-9);  // the only in-limits branch at this elbow yaw
  EXPECT_EQ(solvePositionIk(m, Vec3(0.5, 0, 0), q).status(), Status::kUnreachable);
  EXPECT_EQ(solvePositionIk(m, Vec3(std::nan(""), 0, 0), q).status(), Status::kInvalidInput);
  EXPECT_EQ(solvePositionIk(m, Vec3(0.1, -0.1, 0.1), JointVector::Zero(5)).status(), Status::kInvalidInput);
  // A point inside the reach sphere but behind the shoulder pitch range: no in-limits solution, no NaN.
  Rng rng(1);
  int unreachable = 0;
  for (int k = 0; k < 20000; ++k) {
    const Vec3 p = m.shoulderPosition() + Vec3(rng.uniform(-0.23, 0.23), rng.uniform(-0.23, 0.23), rng.uniform(-0.23, 0.23));
    const auto s = solvePositionIk(m, p, q);
    if (s.ok()) {
      ASSERT_TRUE(m.withinLimits(*s));
      ASSERT_LT((handPosition(m, *s) - p).norm(), 1e-9);
    } else {
      ASSERT_EQ(s.status(), Status::kUnreachable);
      ++unreachable;
    }
  }
  EXPECT_GT(unreachable, 0);
}

TEST(PositionIk, SwivelAngleIsTheRedundancy) {
  const ArmModel m = ArmModel::nao(Side::kRight, 4);
  const JointVector q = deg({20, -40, 30, 50});
  const Vec3 p = handPosition(m, q);
  // Different elbow yaws for the same hand point give different swivel angles, monotonic near q.
  double prev = -1e9;
  int direction = 0;
  for (double dq = -10; dq <= 10; dq += 2) {
    PositionIkOptions o;
    o.elbow_yaw_rad = q[2] + degToRad(dq);
    const auto r = solvePositionIk(m, p, q, o);
    ASSERT_TRUE(r.ok()) << dq;
    ASSERT_LT((handPosition(m, *r) - p).norm(), 1e-9);
    const double sw = elbowSwivelAngle(m, *r);
    ASSERT_TRUE(std::isfinite(sw));
    if (prev > -1e9) {
      const int dir = sw > prev ? 1 : (sw < prev ? -1 : 0);
      ASSERT_NE(dir, 0) << dq;
      if (direction == 0) direction = dir;
      EXPECT_EQ(dir, direction) << "swivel not monotonic in the elbow yaw at " << dq;
    }
    prev = sw;
  }
}

// The swivel search against an independent dense sweep of the elbow yaw (8000 values plus three zooms):
// the answer must be the sweep's solution (within 1e-6 rad) or at least as near to the seed, on random
// in-limit targets and random seeds, for the right and left 4-DOF arm and the 5-DOF arm (seed wrist yaw =
// target's). The goal is the global nearest in >= 99.99 % of cases.
TEST(PositionIk, NearestMatchesDenseElbowYawSweep) {
  struct Config {
    Side side;
    int dof, cases;
  };
  Rng rng(2026);
  int total = 0, worse = 0;
  double worst_extra = 0.0;  // rad: how much farther from the seed than the sweep's answer, worst case
  for (const Config& c : {Config{Side::kRight, 4, 2000}, Config{Side::kLeft, 4, 600}, Config{Side::kRight, 5, 600},
                          Config{Side::kLeft, 5, 400}}) {
    const ArmModel m = ArmModel::nao(c.side, c.dof);
    for (int k = 0; k < c.cases; ++k) {
      const JointVector q = randomInLimits(m, rng);
      const Vec3 p = handPosition(m, q);
      JointVector seed = randomInLimits(m, rng);
      if (c.dof == 5) seed[4] = q[4];
      const auto r = solvePositionIk(m, p, seed);
      ASSERT_TRUE(r.ok()) << "q " << q.transpose() << ": " << r.message();
      ASSERT_TRUE(m.withinLimits(*r));
      ASSERT_LT((handPosition(m, *r) - p).norm(), 1e-9);
      const auto ref = solvePositionIkBySweep(m, p, seed, 8000);
      ASSERT_TRUE(ref.ok()) << ref.message();
      ASSERT_LT((handPosition(m, *ref) - p).norm(), 1e-9);
      ++total;
      const bool same = (*r - *ref).norm() <= 1e-6;
      const bool nearer = (*r - seed).squaredNorm() <= (*ref - seed).squaredNorm() + 1e-12;
      if (!same && !nearer) {
        ++worse;
        worst_extra = std::max(worst_extra, (*r - seed).norm() - (*ref - seed).norm());
        std::printf("farther than the sweep: q %s seed %s cost %.9f vs %.9f\n",
                    testing::PrintToString(q.transpose()).c_str(), testing::PrintToString(seed.transpose()).c_str(),
                    (*r - seed).squaredNorm(), (*ref - seed).squaredNorm());
      }
    }
  }
  std::printf("swivel search vs dense sweep: %d of %d global (%.3f %%), worst miss %.3g rad farther\n", total - worse,
              total, 100.0 * (total - worse) / total, worst_extra);
  EXPECT_LE(worse, total / 10000) << "below 99.99 % global nearest";
}

// Hand points of configurations with one or two joints exactly at a limit (the in-limits family then touches
// the limits, possibly at a single swivel angle), from random seeds and from seeds at the limits: always
// solved, within limits, on the target.
TEST(PositionIk, RoundTripsWithJointsAtTheirLimits) {
  Rng rng(2027);
  for (int dof : {4, 5}) {
    for (Side side : {Side::kRight, Side::kLeft}) {
      const ArmModel m = ArmModel::nao(side, dof);
      int corner_not_recovered = 0, corner_seeded = 0;
      for (int k = 0; k < 4000; ++k) {
        JointVector q = randomInLimits(m, rng);
        const int pinned = 1 + k % 2;
        for (int j = 0; j < pinned; ++j) {
          const int i = static_cast<int>(rng.uniform(0.0, 4.0 - 1e-9));
          q[i] = rng.uniform(0.0, 1.0) < 0.5 ? m.lowerLimits()[i] : m.upperLimits()[i];
        }
        const Vec3 p = handPosition(m, q);
        JointVector seed = k % 3 == 0 ? q : randomInLimits(m, rng);
        if (k % 3 == 1)
          for (int i = 0; i < dof; ++i) seed[i] = rng.uniform(0.0, 1.0) < 0.5 ? m.lowerLimits()[i] : m.upperLimits()[i];
        if (dof == 5) seed[4] = q[4];
        const auto r = solvePositionIk(m, p, seed);
        ASSERT_TRUE(r.ok()) << "dof " << dof << " q " << q.transpose() << ": " << r.message();
        ASSERT_TRUE(m.withinLimits(*r)) << r->transpose();
        ASSERT_LT((handPosition(m, *r) - p).norm(), 1e-9) << "q " << q.transpose();
        // Seeded with the generating configuration, the answer is that configuration (the nearest possible).
        // Known weakness: a seed exactly at a limit, where the in-limit piece of the family is a narrow sliver
        // or a single point, is sometimes not found: counted, at most 1 % allowed. Measured 0.3 % (15 of
        // 5336; 1.1 % before the elbow-yaw-limit candidates near the stretched elbow), mostly the folded
        // elbow-roll limit with the elbow yaw at its limit.
        if (k % 3 == 0) {
          ++corner_seeded;
          if ((*r - seed).squaredNorm() > 1e-12) {
            ++corner_not_recovered;
            std::printf("not recovered from itself: q %s, answer %.3g rad away\n",
                        testing::PrintToString(q.transpose()).c_str(), (*r - seed).norm());
          }
        }
      }
      std::printf("dof %d %s: %d of %d configurations with joints at limits not recovered from themselves\n", dof,
                  toString(side), corner_not_recovered, corner_seeded);
      EXPECT_LE(corner_not_recovered, corner_seeded / 100);
    }
  }
}

// The closed form is exact up to rounding, which near singular arms reaches about 2e-11 m: a tolerance
// below that (down to 1e-13 m) is met by the polish, not refused as a miss, and the polished answer is the
// default tolerance's answer moved by at most 1e-7 rad (near singular arms a 1e-11 m miss is 1e-8 rad of joints),
// so still the nearest solution.
TEST(PositionIk, MeetsTolerancesBelowTheClosedFormsRounding) {
  Rng rng(1213);
  for (int dof : {4, 5}) {
    for (Side side : {Side::kRight, Side::kLeft}) {
      const ArmModel m = ArmModel::nao(side, dof);
      PositionIkOptions tight;
      tight.tolerance_m = 1e-13;
      int polished = 0;
      for (int k = 0; k < 5000; ++k) {
        const JointVector q = randomInLimits(m, rng);
        const Vec3 p = handPosition(m, q);
        JointVector seed = k % 2 == 0 ? JointVector((m.lowerLimits() + m.upperLimits()) / 2) : randomInLimits(m, rng);
        if (dof == 5) seed[4] = q[4];
        const auto loose = solvePositionIk(m, p, seed);
        ASSERT_TRUE(loose.ok()) << loose.message();
        const auto r = solvePositionIk(m, p, seed, tight);
        ASSERT_TRUE(r.ok()) << "dof " << dof << " q " << q.transpose() << ": " << r.message();
        ASSERT_TRUE(m.withinLimits(*r)) << r->transpose();
        EXPECT_LT((handPosition(m, *r) - p).norm(), 1.01e-13) << "q " << q.transpose();
        EXPECT_LT((*r - *loose).norm(), 1e-7) << "q " << q.transpose();  // well inside the 1e-6 rad of "nearest"
        if ((handPosition(m, *loose) - p).norm() > 1e-13) ++polished;
      }
      std::printf("dof %d %s: %d of 5000 answers needed the polish\n", dof, toString(side), polished);
      EXPECT_GT(polished, 0);  // the case is exercised
    }
  }
}

TEST(NumericalIk, PositionSuccessFromRandomSeeds) {
  Rng rng(44), restarts(45);
  const ArmModel m = ArmModel::nao(Side::kRight, 4);
  const int n = 10000;
  int ok = 0, first_attempt = 0;
  for (int k = 0; k < n; ++k) {
    const JointVector q = randomInLimits(m, rng);
    const Vec3 p = handPosition(m, q);
    const auto r = solveNumericalIk(m, p, randomInLimits(m, rng), NumericalIkOptions{}, &restarts);
    if (!r.ok()) continue;
    ++ok;
    first_attempt += r->restarts == 0 ? 1 : 0;
    ASSERT_TRUE(m.withinLimits(r->q));
    ASSERT_LT((handPosition(m, r->q) - p).norm(), 1e-9);
  }
  std::printf("numerical position IK: %d/%d solved, %d on the first attempt\n", ok, n, first_attempt);
  EXPECT_GE(ok, static_cast<int>(0.999 * n));
}

TEST(NumericalIk, PoseSuccessFromRandomSeeds) {
  Rng rng(46), restarts(47);
  for (int dof : {4, 5}) {
    const ArmModel m = ArmModel::nao(Side::kRight, dof);
    const int n = 5000;
    int ok = 0;
    NumericalIkOptions o;
    o.position_only = false;
    for (int k = 0; k < n; ++k) {
      const JointVector q = randomInLimits(m, rng);
      const Pose T = handPose(m, q);
      const auto r = solveNumericalIk(m, T, randomInLimits(m, rng), o, &restarts);
      if (!r.ok()) continue;
      ++ok;
      const Pose T2 = handPose(m, r->q);
      ASSERT_LT((T2.translation() - T.translation()).norm(), 1e-9);
      ASSERT_LT(rotationAngle(T2.linear(), T.linear()), 1e-9);
      ASSERT_TRUE(m.withinLimits(r->q));
    }
    std::printf("numerical pose IK (%d-DOF): %d/%d solved\n", dof, ok, n);
    EXPECT_GE(ok, static_cast<int>(0.999 * n));
  }
}

TEST(NumericalIk, UnreachableTargetTimesOutCleanly) {
  Rng rng(1);
  const ArmModel m = ArmModel::nao(Side::kRight, 4);
  NumericalIkOptions o;
  o.max_restarts = 3;
  const auto r = solveNumericalIk(m, Vec3(0.6, 0, 0), JointVector::Zero(4), o, &rng);
  EXPECT_EQ(r.status(), Status::kTimeout);
  EXPECT_NE(r.message().find("best position error"), std::string::npos);
}

TEST(Workspace, JointGridPointsAreFkOfInLimitConfigurations) {
  const ArmModel m = ArmModel::nao(Side::kRight, 4);
  const auto pts = sampleWorkspaceJointGrid(m, degToRad(20));
  // ceil(range/step)+1 samples per joint: 13 * 6 * 13 * 6.
  EXPECT_EQ(pts.size(), 13u * 6u * 13u * 6u);
  for (const Vec3& p : pts) {
    ASSERT_LE((p - m.shoulderPosition()).norm(), m.maxReach() + 1e-12);
    ASSERT_TRUE(solvePositionIk(m, p, (m.lowerLimits() + m.upperLimits()) / 2).ok()) << p.transpose();
  }
  EXPECT_THROW(sampleWorkspaceJointGrid(m, 0.0), ConfigError);
  EXPECT_THROW(sampleWorkspaceJointGrid(m, 1e-5), ConfigError);
}

TEST(Workspace, GeometricPointsAreReachableAndCoverJointSamples) {
  const ArmModel m = ArmModel::nao(Side::kRight, 4);
  const double spacing = 0.02;
  const auto pts = sampleWorkspaceGeometric(m, spacing);
  ASSERT_GT(pts.size(), 100u);
  for (const Vec3& p : pts) ASSERT_TRUE(solvePositionIk(m, p, JointVector::Zero(4)).ok()) << p.transpose();
  EXPECT_THROW(sampleWorkspaceGeometric(m, -1.0), ConfigError);
}

TEST(Workspace, ReachabilityMapQueriesAndExactDistanceTransform) {
  const ArmModel m = ArmModel::nao(Side::kRight, 4);
  const double voxel = 0.01;
  const ReachabilityMap map = ReachabilityMap::build(m, voxel);
  ASSERT_GT(map.reachableCount(), 1000u);
  Rng rng(3);
  // Hand points of random in-limit configurations: the reported distance is the distance from the centre of
  // their voxel to the nearest reachable centre (brute force), so within half a voxel diagonal of the
  // distance from the point itself; most of them fall in a reachable voxel.
  const auto centres = map.reachableCentres();
  ASSERT_EQ(centres.size(), map.reachableCount());
  int inside = 0;
  const int n = 1000;
  for (int k = 0; k < n; ++k) {
    const Vec3 p = handPosition(m, randomInLimits(m, rng));
    const double d = map.distanceToReachable(p);
    ASSERT_EQ(map.isReachable(p), d == 0.0);
    double best = 1e9;
    for (const Vec3& c : centres) best = std::min(best, (c - p).norm());
    ASSERT_LE(d, best + 0.5 * std::sqrt(3.0) * voxel + 1e-6) << p.transpose();
    ASSERT_LE(best, 2.0 * voxel) << "hand point far from every reachable centre: " << p.transpose();
    inside += map.isReachable(p) ? 1 : 0;
  }
  EXPECT_GT(inside, 0.8 * n);
  // Distance transform equals brute force over the reachable centres (at voxel centres).
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3i v(static_cast<int>(rng.uniformInt(0, map.dims().x() - 1)),
                            static_cast<int>(rng.uniformInt(0, map.dims().y() - 1)),
                            static_cast<int>(rng.uniformInt(0, map.dims().z() - 1)));
    const Vec3 c = map.origin() + voxel * (v.cast<double>() + Vec3::Constant(0.5));
    double best = 1e9;
    for (const Vec3& r : centres) best = std::min(best, (r - c).norm());
    ASSERT_NEAR(map.distanceToReachable(c), best, 1e-6) << c.transpose();
  }
  // Far outside the grid: not reachable, distance at least the gap to the reach sphere.
  const Vec3 far(2.0, 0.0, 0.0);
  EXPECT_FALSE(map.isReachable(far));
  EXPECT_GE(map.distanceToReachable(far), (far - m.shoulderPosition()).norm() - m.maxReach() - voxel);
  EXPECT_THROW(ReachabilityMap::build(m, 0.0), ConfigError);
}

// distanceToReachable's interval against dense FK sampling (every sample is a reachable hand point, so the
// sampled minimum is an upper bound on the true distance: the certified lower bound may never exceed it) and
// against the voxel reachability map (within its voxel resolution).
TEST(Workspace, DistanceToReachableBoundsDenseFkSamplesAndVoxelMap) {
  for (int dof : {4, 5}) {
    const ArmModel m = ArmModel::nao(Side::kRight, dof);
    Rng rng(77 + dof);
    std::vector<Vec3> fk;
    for (int k = 0; k < 300000; ++k) fk.push_back(handPosition(m, randomInLimits(m, rng)));
    for (const Vec3& p : sampleWorkspaceJointGrid(m, degToRad(10))) fk.push_back(p);
    // The voxel map holds the wrist yaw at 0, so it describes the 4-DOF arm only.
    const double voxel = 0.01;
    const std::optional<ReachabilityMap> map =
        dof == 4 ? std::optional<ReachabilityMap>(ReachabilityMap::build(m, voxel)) : std::nullopt;
    const ReachDistanceOptions o;
    int outside = 0, unconverged = 0;
    double worst_gap = 0.0;
    for (int k = 0; k < (dof == 4 ? 150 : 40); ++k) {
      const Vec3 p = m.shoulderPosition() + Vec3(rng.uniform(-0.35, 0.35), rng.uniform(-0.35, 0.35), rng.uniform(-0.35, 0.35));
      const ReachDistance d = distanceToReachable(m, p, o);
      // The 4-DOF search closes the gap within the box budget; the 5-DOF one (a fifth dimension) usually runs
      // out of boxes first (known limitation), and its bounds must still hold.
      if (dof == 4) { ASSERT_TRUE(d.converged) << p.transpose(); }
      unconverged += d.converged ? 0 : 1;
      ASSERT_LE(d.lower_bound_m, d.upper_bound_m);
      if (d.converged) { ASSERT_LE(d.upper_bound_m - d.lower_bound_m, o.tolerance_m + 1e-12); }
      ASSERT_TRUE(m.withinLimits(d.nearest_q));
      ASSERT_NEAR((handPosition(m, d.nearest_q) - p).norm(), d.upper_bound_m, 1e-9);
      double sampled = 1e9;
      for (const Vec3& x : fk) sampled = std::min(sampled, (x - p).norm());
      ASSERT_LE(d.lower_bound_m, sampled + 1e-12) << "lower bound above a reachable sample: " << p.transpose();
      // The samples are dense enough to come within a few millimetres of the nearest reachable point.
      if (d.converged) { ASSERT_LE(sampled - d.lower_bound_m, 0.006) << p.transpose(); }
      worst_gap = std::max(worst_gap, sampled - d.lower_bound_m);
      // Inside its grid the map's distance is between reachable voxel centres: within a voxel diagonal of the
      // true distance (outside the grid it adds the distance to the grid box, an overestimate).
      const bool in_grid = map && (p - map->origin()).minCoeff() > 0.0 &&
                           (map->origin() + voxel * map->dims().cast<double>() - p).minCoeff() > 0.0;
      if (in_grid) { ASSERT_NEAR(map->distanceToReachable(p), d.lower_bound_m, std::sqrt(3.0) * voxel + o.tolerance_m) << p.transpose(); }
      outside += d.lower_bound_m > 0.0 ? 1 : 0;
    }
    std::printf("distanceToReachable (%d-DOF): %d points outside, %d not converged, worst sampled - lower bound "
                "%.4f m\n", dof, outside, unconverged, worst_gap);
    EXPECT_GT(outside, 10);
    // Reachable points give 0 (exactly when the position IK with wrist yaw 0 reaches them); non-finite ones
    // infinite bounds.
    for (int k = 0; k < 200; ++k) {
      const Vec3 p = handPosition(m, randomInLimits(m, rng));
      const ReachDistance d = distanceToReachable(m, p);
      ASSERT_EQ(d.lower_bound_m, 0.0);
      if (dof == 4) { ASSERT_EQ(d.upper_bound_m, 0.0); }
      ASSERT_LE(d.upper_bound_m, o.tolerance_m);
    }
    const ReachDistance bad = distanceToReachable(m, Vec3(std::nan(""), 0, 0));
    EXPECT_FALSE(bad.converged);
    EXPECT_TRUE(std::isinf(bad.lower_bound_m));
  }
}

TEST(Workspace, PcdAndPlyExports) {
  const std::string dir = naograsp::test::makeTempDir("kin_ws");
  const std::vector<Vec3> pts = {Vec3(0.1, -0.2, 0.3), Vec3(-0.5, 0.25, 1.0)};
  writeWorkspaceCloud(dir + "/w.pcd", pts);
  writeWorkspaceCloud(dir + "/w.PLY", pts);
  const std::string pcd = readFile(dir + "/w.pcd");
  ASSERT_NE(pcd.find("POINTS 2\nDATA binary\n"), std::string::npos);
  const std::size_t hdr = pcd.find("DATA binary\n") + 12;
  ASSERT_EQ(pcd.size(), hdr + 24);
  float v[6];
  std::memcpy(v, pcd.data() + hdr, 24);
  EXPECT_FLOAT_EQ(v[1], -0.2f);
  EXPECT_FLOAT_EQ(v[5], 1.0f);
  const std::string ply = readFile(dir + "/w.PLY");
  ASSERT_EQ(ply.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  const std::size_t ph = ply.find("end_header\n") + 11;
  ASSERT_EQ(ply.size(), ph + 24);
  std::memcpy(v, ply.data() + ph, 24);
  EXPECT_FLOAT_EQ(v[3], -0.5f);
  EXPECT_THROW(writeWorkspaceCloud(dir + "/w.txt", pts), ConfigError);
  EXPECT_FALSE(std::filesystem::exists(dir + "/w.txt"));
  EXPECT_THROW(writeWorkspaceCloud(dir + "/missing/w.pcd", pts), IoError);
}

}  // namespace
}  // namespace naograsp::kinematics
