#pragma once
/// \file Internal to the physics module: a compiled MuJoCo model and its data, owned (built only with MuJoCo).

#include <memory>
#include <string>
#include <vector>

#include "mjcf.hpp"

struct mjModel_;
struct mjData_;

namespace naograsp::physics::detail {

/// A compiled model of a scene with the servos set up: the kv of every servo chosen for critical damping at
/// the configuration `q0` (arm joints in the model's order, 5; hand value last).
class SimModel {
 public:
  /// Compiles `scene`'s MJCF; throws ConfigError with MuJoCo's message if it refuses the model.
  SimModel(const SceneSpec& scene, const std::vector<double>& q0);
  ~SimModel();
  SimModel(const SimModel&) = delete;
  SimModel& operator=(const SimModel&) = delete;

  mjModel_* m() const { return m_; }
  mjData_* d() const { return d_; }
  const std::vector<ServoGains>& gains() const { return gains_; }
  /// qpos / qvel address of each servo's joint (gains() order).
  const std::vector<int>& qposAdr() const { return qpos_adr_; }
  const std::vector<int>& dofAdr() const { return dof_adr_; }
  /// Sets every servo's reference: ctrl = q_ref + (kv / kp) qd_ref.
  void setReference(const std::vector<double>& q_ref, const std::vector<double>& qd_ref);
  /// The servo's demand before the force range clamps it.
  double demand(int servo) const;
  const std::string& mjcf() const { return mjcf_; }

 private:
  mjModel_* m_ = nullptr;
  mjData_* d_ = nullptr;
  std::vector<ServoGains> gains_;
  std::vector<int> qpos_adr_, dof_adr_;
  std::string mjcf_;
};

}  // namespace naograsp::physics::detail
