#include "mujoco_model.hpp"

#if NAOGRASP_HAVE_MUJOCO

#include <mujoco/mujoco.h>

#include <cmath>
#include <cstring>

#include "naograsp/core/error.hpp"

namespace naograsp::physics::detail {

SimModel::SimModel(const SceneSpec& scene, const std::vector<double>& q0) : gains_(servoGains(scene.side)) {
  mjcf_ = makeMjcf(scene, gains_);
  // Compiled from memory (MuJoCo's virtual file system); the struct is large (about 2 MB): on the heap.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* name = "naograsp_rehearsal.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name, int(mjcf_.size())) != 0) throw ConfigError("MuJoCo: cannot make the model file");
  const int idx = mj_findFileVFS(vfs.get(), name);
  std::memcpy(vfs->filedata[idx], mjcf_.data(), mjcf_.size());
  char error[1000] = "";
  m_ = mj_loadXML(name, vfs.get(), error, sizeof error);
  mj_deleteVFS(vfs.get());
  if (!m_) throw ConfigError(std::string("MuJoCo refused the generated model: ") + error);
  d_ = mj_makeData(m_);
  for (const auto& g : gains_) {
    const int j = mj_name2id(m_, mjOBJ_JOINT, g.joint.c_str());
    if (j < 0) throw ConfigError("MuJoCo model: no joint " + g.joint);
    qpos_adr_.push_back(m_->jnt_qposadr[j]);
    dof_adr_.push_back(m_->jnt_dofadr[j]);
  }
  // Critical damping at q0: kv = 2 sqrt(kp M_ii), M from MuJoCo's joint-space inertia (with armature).
  for (std::size_t i = 0; i < gains_.size() && i < q0.size(); ++i) d_->qpos[qpos_adr_[i]] = q0[i];
  // Digits at the hand's mimic angles, so that the equality constraints start satisfied.
  for (int e = 0; e < m_->neq; ++e) {
    const int j1 = m_->eq_obj1id[e], j2 = m_->eq_obj2id[e];
    d_->qpos[m_->jnt_qposadr[j1]] = m_->eq_data[e * mjNEQDATA + 1] * d_->qpos[m_->jnt_qposadr[j2]];
  }
  mj_forward(m_, d_);
  std::vector<mjtNum> M(std::size_t(m_->nv) * std::size_t(m_->nv));
  mj_fullM(m_, M.data(), d_->qM);
  for (std::size_t i = 0; i < gains_.size(); ++i) {
    const int a = mj_name2id(m_, mjOBJ_ACTUATOR, (gains_[i].joint + "_servo").c_str());
    const int dof = dof_adr_[i];
    const double Mii = M[std::size_t(dof) * std::size_t(m_->nv) + std::size_t(dof)];
    gains_[i].kv = 2.0 * std::sqrt(gains_[i].kp * Mii);
    m_->actuator_biasprm[a * mjNBIAS + 2] = -gains_[i].kv;
  }
  mj_forward(m_, d_);
}

SimModel::~SimModel() {
  if (d_) mj_deleteData(d_);
  if (m_) mj_deleteModel(m_);
}

void SimModel::setReference(const std::vector<double>& q_ref, const std::vector<double>& qd_ref) {
  for (std::size_t i = 0; i < gains_.size(); ++i) d_->ctrl[i] = q_ref[i] + gains_[i].kv / gains_[i].kp * qd_ref[i];
}

double SimModel::demand(int servo) const {
  const auto& g = gains_[std::size_t(servo)];
  return g.kp * (d_->ctrl[servo] - d_->qpos[qpos_adr_[std::size_t(servo)]]) - g.kv * d_->qvel[dof_adr_[std::size_t(servo)]];
}

}  // namespace naograsp::physics::detail

#endif  // NAOGRASP_HAVE_MUJOCO
