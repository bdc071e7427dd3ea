#include "naograsp/peers/kdl_arm.hpp"

#if NAOGRASP_HAVE_URDF && NAOGRASP_HAVE_KDL
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_lma.hpp>
#include <urdf_parser/urdf_parser.h>
#define NAOGRASP_PEERS_KDL 1
#else
#define NAOGRASP_PEERS_KDL 0
#endif

#include <vector>

namespace naograsp::peers {

#if NAOGRASP_PEERS_KDL
struct KdlArm::Impl {
  KDL::Chain chain;
  std::unique_ptr<KDL::ChainFkSolverPos_recursive> fk;
  std::unique_ptr<KDL::ChainIkSolverPos_LMA> lma_position, lma_pose;
};

namespace {
KDL::Frame toKdl(const Pose& T) {
  KDL::Frame F;
  for (int r = 0; r < 3; ++r) {
    F.p(r) = T.translation()[r];
    for (int c = 0; c < 3; ++c) F.M(r, c) = T.linear()(r, c);
  }
  return F;
}
}  // namespace

bool KdlArm::available() { return true; }

std::unique_ptr<KdlArm> KdlArm::fromUrdf(const std::string& urdf_path, int dof) {
  const auto model = urdf::parseURDFFile(urdf_path);
  if (!model) return nullptr;
  std::vector<urdf::JointConstSharedPtr> joints;
  for (auto link = model->getLink("r_gripper"); link && link->parent_joint;
       link = model->getLink(link->parent_joint->parent_link_name))
    joints.push_back(link->parent_joint);
  std::unique_ptr<KdlArm> arm(new KdlArm());
  KDL::Chain& chain = arm->impl_->chain;
  for (auto it = joints.rbegin(); it != joints.rend(); ++it) {
    const urdf::Joint& j = **it;
    const urdf::Pose& o = j.parent_to_joint_origin_transform;
    double x, y, z, w;
    o.rotation.getQuaternion(x, y, z, w);
    KDL::Vector p(o.position.x, o.position.y, o.position.z);
    if (j.name == "RHand") p.z(-0.01231);
    const KDL::Frame F(KDL::Rotation::Quaternion(x, y, z, w), p);
    const bool moving = j.type == urdf::Joint::REVOLUTE && j.name != "RHand" && !(dof == 4 && j.name == "RWristYaw");
    if (moving) {
      const KDL::Vector axis = F.M * KDL::Vector(j.axis.x, j.axis.y, j.axis.z);
      chain.addSegment(KDL::Segment(j.child_link_name, KDL::Joint(j.name, F.p, axis, KDL::Joint::RotAxis), F));
    } else {
      chain.addSegment(KDL::Segment(j.child_link_name, KDL::Joint(j.name, KDL::Joint::None), F));
    }
  }
  if (static_cast<int>(chain.getNrOfJoints()) != dof) return nullptr;
  Eigen::Matrix<double, 6, 1> position, pose;
  position << 1, 1, 1, 0, 0, 0;
  pose << 1, 1, 1, 0.01, 0.01, 0.01;
  arm->impl_->fk = std::make_unique<KDL::ChainFkSolverPos_recursive>(chain);
  arm->impl_->lma_position = std::make_unique<KDL::ChainIkSolverPos_LMA>(chain, position, 1e-10, 500, 1e-15);
  arm->impl_->lma_pose = std::make_unique<KDL::ChainIkSolverPos_LMA>(chain, pose, 1e-10, 500, 1e-15);
  return arm;
}

int KdlArm::dof() const { return static_cast<int>(impl_->chain.getNrOfJoints()); }

Vec3 KdlArm::handPosition(const JointVector& q) const {
  KDL::JntArray j(static_cast<unsigned>(q.size()));
  for (Eigen::Index i = 0; i < q.size(); ++i) j(static_cast<unsigned>(i)) = q[i];
  KDL::Frame F;
  impl_->fk->JntToCart(j, F);
  return Vec3(F.p.x(), F.p.y(), F.p.z());
}

int KdlArm::solveLma(const JointVector& seed, const Pose& target, bool position_only, JointVector& out) {
  const unsigned n = static_cast<unsigned>(seed.size());
  KDL::JntArray s(n), o(n);
  for (unsigned i = 0; i < n; ++i) s(i) = seed[i];
  const int rc = (position_only ? impl_->lma_position : impl_->lma_pose)->CartToJnt(s, toKdl(target), o);
  out.resize(n);
  for (unsigned i = 0; i < n; ++i) out[i] = o(i);
  return rc;
}
#else
struct KdlArm::Impl {};
bool KdlArm::available() { return false; }
std::unique_ptr<KdlArm> KdlArm::fromUrdf(const std::string&, int) { return nullptr; }
int KdlArm::dof() const { return 0; }
Vec3 KdlArm::handPosition(const JointVector&) const { return Vec3::Zero(); }
int KdlArm::solveLma(const JointVector&, const Pose&, bool, JointVector&) { return -1; }
#endif

KdlArm::KdlArm() : impl_(std::make_unique<Impl>()) {}
KdlArm::~KdlArm() = default;

}  // namespace naograsp::peers
