#include "naograsp/physics/rehearsal.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <map>

#include "mjcf.hpp"
#include "mujoco_model.hpp"
#include "run_inputs.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/kinematics/forward.hpp"

#if NAOGRASP_HAVE_MUJOCO
#include <mujoco/mujoco.h>
#endif

namespace naograsp::physics {

namespace {

constexpr const char* kNotBuilt = "not built with MuJoCo (install libmujoco-dev and reconfigure)";
constexpr double kSettleS = 0.5;     // simulated after the last key: the released object comes to rest
constexpr double kSampleDtS = 0.01;  // the plot's and the report's sampling

}  // namespace

bool available() { return NAOGRASP_HAVE_MUJOCO != 0; }

std::string engineVersion() {
#if NAOGRASP_HAVE_MUJOCO
  return std::string("MuJoCo ") + mj_versionString();
#else
  return kNotBuilt;
#endif
}

std::string armMjcf(kinematics::Side side, double payload_kg) {
  detail::SceneSpec sc;
  sc.side = side;
  sc.has_body = false;
  sc.payload_at_hand_kg = payload_kg;
  return detail::makeMjcf(sc, detail::servoGains(side));
}

#if NAOGRASP_HAVE_MUJOCO

namespace {

enum class GeomGroup { kHand, kArm, kObject, kWorld };

GeomGroup groupOf(const mjModel* m, int g) {
  const char* n = mj_id2name(m, mjOBJ_GEOM, g);
  const std::string name = n ? n : "";
  if (name.rfind(detail::kHandGeomPrefix, 0) == 0) return GeomGroup::kHand;
  if (name.rfind(detail::kArmGeomPrefix, 0) == 0) return GeomGroup::kArm;
  if (name == detail::kObjectGeom) return GeomGroup::kObject;
  return GeomGroup::kWorld;
}

/// "table", "obstacle", "torso", ... : a world geom's kind for the contact names.
std::string kindOf(const mjModel* m, int g) {
  const char* n = mj_id2name(m, mjOBJ_GEOM, g);
  std::string name = n ? n : "geom";
  if (name.rfind("hand_", 0) == 0) return "hand";
  if (name == "arm_upper") return "upper arm";
  if (name == "arm_forearm") return "forearm";
  if (name == "table_solid") return "table";
  while (!name.empty() && std::isdigit(static_cast<unsigned char>(name.back()))) name.pop_back();
  return name;
}

void addContact(std::map<std::string, ContactEvent>& events, const std::string& what, double t, double depth) {
  auto [it, fresh] = events.try_emplace(what);
  ContactEvent& e = it->second;
  if (fresh) {
    e.what = what;
    e.first_time_s = t;
  }
  e.last_time_s = t;
  ++e.steps;
  e.max_depth_m = std::max(e.max_depth_m, depth);
}

std::vector<ContactEvent> listOf(const std::map<std::string, ContactEvent>& m) {
  std::vector<ContactEvent> v;
  for (const auto& [k, e] : m) v.push_back(e);
  return v;
}

Pose bodyPose(const mjModel* m, const mjData* d, int body) {
  Pose T = Pose::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = d->xmat[9 * body + 3 * r + c];
  T.translation() = Vec3(d->xpos[3 * body], d->xpos[3 * body + 1], d->xpos[3 * body + 2]);
  return T;
}

std::string fmt(double v, int digits = 3) {
  char b[48];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

}  // namespace

Result<RehearsalResult> rehearseRun(const std::string& run_dir, const RehearsalOptions& opt,
                                    const RehearsalLimits& limits) {
  const auto wall0 = std::chrono::steady_clock::now();
  if (!(opt.time_scale > 0.0 && opt.time_scale <= 100.0))
    throw ConfigError("rehearsal: time_scale = " + std::to_string(opt.time_scale) + " (must be in (0, 100])");
  detail::RunInputs in = detail::readRunInputs(run_dir);
  if (opt.payload_kg) {
    if (!(*opt.payload_kg > 0.0 && *opt.payload_kg <= 5.0))
      throw ConfigError("rehearsal: payload_kg = " + std::to_string(*opt.payload_kg) + " (must be in (0, 5] kg)");
    in.payload_kg = *opt.payload_kg;
    in.scene.object.mass_kg = *opt.payload_kg;
  }
  in.scene.object.T_torso_object.translation() += opt.object_shift_m;
  for (const auto& b : opt.extra_boxes) in.scene.obstacles.push_back(b);
  const double k = 1.0 / opt.time_scale;  // simulated time = k * trajectory time
  const std::size_t nj = in.tracks.size();

  // Start: every track at time 0 (the arm at its start joints, wrist and hand at their first values).
  std::vector<double> q_ref(nj), qd_ref(nj);
  for (std::size_t i = 0; i < nj; ++i) in.tracks[i].at(0.0, q_ref[i], qd_ref[i]);
  std::unique_ptr<detail::SimModel> sim;
  try {
    sim = std::make_unique<detail::SimModel>(in.scene, q_ref);
  } catch (const ConfigError& e) {
    return Result<RehearsalResult>::failure(Status::kInvalidInput, e.what());
  }
  mjModel* m = sim->m();
  mjData* d = sim->d();
  const int object_body = mj_name2id(m, mjOBJ_BODY, "object");
  const int wrist_body = mj_name2id(m, mjOBJ_BODY, "wrist");
  std::vector<GeomGroup> group(std::size_t(m->ngeom));
  for (int g = 0; g < m->ngeom; ++g) group[std::size_t(g)] = groupOf(m, g);

  RehearsalResult r;
  r.engine = engineVersion();
  r.grasp_mode = in.grasp_mode;
  r.payload_kg = in.payload_kg;
  r.limits = limits;
  r.timestep_s = m->opt.timestep;
  r.waypoint_times_s = {k * in.t_p0, k * in.t_p1, k * in.t_p2, k * in.t_p3, k * in.t_p4};
  r.model_notes = detail::modelNotes();
  for (const auto& g : sim->gains()) {
    JointReport j;
    j.name = g.joint;
    j.force_range_Nm = g.range_Nm;
    r.joints.push_back(j);
    r.model_notes.push_back(g.joint + ": kp " + fmt(g.kp, 4) + " N m/rad, kv " + fmt(g.kv, 3) + " N m s/rad, range +-" +
                            fmt(g.range_Nm, 4) + " N m, back-EMF damping " + fmt(g.damping, 3) + " N m s/rad");
  }

  // The run's own account of where the object is: rigid with the commanded hand from p2 (the hand frame from
  // the commanded joints' FK).
  const auto arm5 = kinematics::ArmModel::nao(in.scene.side, 5);
  auto commandedHand = [&](double t_traj) {
    JointVector q(5);
    double v, dv;
    for (int i = 0; i < 5; ++i) {
      in.tracks[std::size_t(i)].at(t_traj, v, dv);
      q[i] = v;
    }
    return kinematics::handPose(arm5, q);
  };
  const Pose T_object0 = in.scene.object.T_torso_object;
  const Pose T_hand_object = commandedHand(in.t_p2).inverse() * T_object0;
  const Vec3 expected_p4 = (commandedHand(in.t_p4) * T_hand_object).translation();
  r.lift_commanded_m = commandedHand(in.t_p3).translation().z() - commandedHand(in.t_p2).translation().z();
  const Vec3 hand_point_wrist = arm5.handOffsetFromWrist();

  const double t_end = k * in.duration_s + kSettleS;
  const int steps = int(std::ceil(t_end / m->opt.timestep));
  std::map<std::string, ContactEvent> before, arm_c, after, target_early;
  bool have_grip_ref = false;
  Vec3 grip_ref = Vec3::Zero();
  double z_at_p3 = T_object0.translation().z();
  bool p3_seen = false, p4_seen = false;
  int next_sample = 0;
  for (int s = 0; s <= steps; ++s) {
    const double t = s * m->opt.timestep;
    const double tt = t / k;  // trajectory time
    for (std::size_t i = 0; i < nj; ++i) {
      in.tracks[i].at(tt, q_ref[i], qd_ref[i]);
      qd_ref[i] /= k;
    }
    sim->setReference(q_ref, qd_ref);
    if (s > 0) mj_step(m, d);  // state at time t after this (s steps of dt)
    else mj_forward(m, d);
    if (opt.ideal_tracking) {  // the arm exactly on the commanded motion (a diagnosis: the plan itself)
      for (std::size_t i = 0; i + 1 < nj; ++i) {
        d->qpos[sim->qposAdr()[i]] = q_ref[i];
        d->qvel[sim->dofAdr()[i]] = qd_ref[i];
      }
      mj_forward(m, d);
    }
    // Tracking, saturation, forces.
    for (std::size_t i = 0; i < nj; ++i) {
      const double err = std::abs(q_ref[i] - d->qpos[sim->qposAdr()[i]]);
      JointReport& j = r.joints[i];
      if (err > j.max_tracking_error_rad) {
        j.max_tracking_error_rad = err;
        j.max_tracking_error_time_s = t;
      }
      if (std::abs(sim->demand(int(i))) > j.force_range_Nm) j.saturated_s += m->opt.timestep;
      j.peak_force_Nm = std::max(j.peak_force_Nm, std::abs(d->actuator_force[i]));
    }
    // Contacts.
    for (int c = 0; c < d->ncon; ++c) {
      const mjContact& con = d->contact[c];
      if (con.dist > 0) continue;
      GeomGroup a = group[std::size_t(con.geom1)], b = group[std::size_t(con.geom2)];
      int ga = con.geom1, gb = con.geom2;
      if (b == GeomGroup::kHand || (b == GeomGroup::kArm && a != GeomGroup::kHand)) {
        std::swap(a, b);
        std::swap(ga, gb);
      }
      const double depth = -con.dist;
      if (a == GeomGroup::kArm) addContact(arm_c, kindOf(m, ga) + "-" + kindOf(m, gb), t, depth);
      else if (a == GeomGroup::kHand && b != GeomGroup::kObject)
        addContact(t < k * in.t_p2 ? before : after, "hand-" + kindOf(m, gb), t, depth);
      else if (a == GeomGroup::kHand && t < k * in.t_p2)
        addContact(target_early, std::string(mj_id2name(m, mjOBJ_GEOM, ga)) + "-object", t, depth);
    }
    // The object.
    const Pose T_obj = bodyPose(m, d, object_body);
    const Pose T_hand = bodyPose(m, d, wrist_body) * Eigen::Translation3d(hand_point_wrist);
    if (!p3_seen && t >= k * in.t_p3) {
      p3_seen = true;
      z_at_p3 = T_obj.translation().z();
    }
    if (t >= k * in.t_p2_closed && t <= k * in.t_p4) {
      const Vec3 in_hand = T_hand.inverse() * T_obj.translation();
      if (!have_grip_ref) {
        have_grip_ref = true;
        grip_ref = in_hand;
      }
      r.slip_m = std::max(r.slip_m, (in_hand - grip_ref).norm());
    }
    if (!p4_seen && t >= k * in.t_p4) {
      p4_seen = true;
      r.place_error_m = (T_obj.translation() - expected_p4).norm();
    }
    if (s == steps) {
      r.end_error_m = (T_obj.translation() - expected_p4).norm();
      const double c = std::clamp(T_obj.linear().col(2).dot(T_object0.linear().col(2)), -1.0, 1.0);
      r.end_tilt_rad = std::acos(c);
    }
    if (t + 1e-12 >= next_sample * kSampleDtS) {
      ++next_sample;
      RehearsalSample smp;
      smp.t_s = t;
      smp.q_cmd = q_ref;
      for (std::size_t i = 0; i < nj; ++i) smp.q_sim.push_back(d->qpos[sim->qposAdr()[i]]);
      smp.object_position = T_obj.translation();
      r.samples.push_back(std::move(smp));
    }
  }
  r.steps = steps;
  r.duration_s = t_end;
  r.lift_gained_m = z_at_p3 - T_object0.translation().z();
  r.hand_contacts_before_grasp = listOf(before);
  r.arm_contacts = listOf(arm_c);
  r.hand_contacts_after_grasp = listOf(after);
  r.hand_target_contacts_before_grasp = listOf(target_early);

  // Verdicts (the arm joints and the wrist; the hand's servo is meant to push against the object).
  std::string why;
  for (std::size_t i = 0; i + 1 < nj && why.empty(); ++i) {
    const auto& j = r.joints[i];
    if (j.max_tracking_error_rad > limits.max_tracking_error_rad)
      why = j.name + " tracking error " + fmt(j.max_tracking_error_rad * 180.0 / kPi) + " deg at " +
            fmt(j.max_tracking_error_time_s) + " s (limit " + fmt(limits.max_tracking_error_rad * 180.0 / kPi) + ")";
    else if (j.saturated_s > limits.max_saturated_s)
      why = j.name + " saturated " + fmt(j.saturated_s) + " s (limit " + fmt(limits.max_saturated_s) + ")";
  }
  if (why.empty() && !r.hand_contacts_before_grasp.empty())
    why = r.hand_contacts_before_grasp.front().what + " contact at " + fmt(r.hand_contacts_before_grasp.front().first_time_s) +
          " s (before p2)";
  if (why.empty() && !r.arm_contacts.empty())
    why = r.arm_contacts.front().what + " contact at " + fmt(r.arm_contacts.front().first_time_s) + " s";
  r.dynamics_pass = why.empty();
  r.dynamics_reason = why;
  why.clear();
  if (r.lift_gained_m < limits.min_lift_share * r.lift_commanded_m)
    why = "object lifted " + fmt(r.lift_gained_m * 1000.0) + " mm at p3 of the hand's " + fmt(r.lift_commanded_m * 1000.0) + " mm";
  else if (r.slip_m > limits.max_slip_m)
    why = "object slipped " + fmt(r.slip_m * 1000.0) + " mm in the hand during the carry";
  else if (r.place_error_m > limits.max_place_error_m)
    why = "object " + fmt(r.place_error_m * 1000.0) + " mm from its place at p4";
  else if (r.end_tilt_rad > limits.max_end_tilt_rad)
    why = "object tilted " + fmt(r.end_tilt_rad * 180.0 / kPi) + " deg at the end";
  r.grasp_pass = why.empty();
  r.grasp_reason = why;
  r.wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - wall0).count();
  return r;
}

Result<HoldingTorques> holdingTorques(kinematics::Side side, const JointVector& q, double payload_kg) {
  if (q.size() != 5) throw ConfigError("holdingTorques: q has " + std::to_string(q.size()) + " entries, expected 5");
  detail::SceneSpec sc;
  sc.side = side;
  sc.has_body = false;
  sc.payload_at_hand_kg = payload_kg;
  std::vector<double> q0(q.data(), q.data() + 5);
  q0.push_back(1.0);
  std::unique_ptr<detail::SimModel> sim;
  try {
    sim = std::make_unique<detail::SimModel>(sc, q0);
  } catch (const ConfigError& e) {
    return Result<HoldingTorques>::failure(Status::kInvalidInput, e.what());
  }
  mjModel* m = sim->m();
  mjData* d = sim->d();
  m->opt.disableflags |= mjDSBL_CONTACT;
  HoldingTorques h;
  h.inverse_Nm = JointVector::Zero(5);
  h.servo_Nm = JointVector::Zero(5);
  h.servo_error_rad = JointVector::Zero(5);
  mju_zero(d->qvel, m->nv);
  mju_zero(d->qacc, m->nv);
  mj_inverse(m, d);
  for (int i = 0; i < 5; ++i) h.inverse_Nm[i] = d->qfrc_inverse[sim->dofAdr()[std::size_t(i)]];
  const std::vector<double> zero(q0.size(), 0.0);
  sim->setReference(q0, zero);
  for (int s = 0; s < 2000; ++s) mj_step(m, d);
  for (int i = 0; i < 5; ++i) {
    h.servo_Nm[i] = d->actuator_force[i];
    h.servo_error_rad[i] = q0[std::size_t(i)] - d->qpos[sim->qposAdr()[std::size_t(i)]];
  }
  return h;
}

Result<ModelPoints> modelPoints(kinematics::Side side, const JointVector& q, double h) {
  if (q.size() != 5) throw ConfigError("modelPoints: q has " + std::to_string(q.size()) + " entries, expected 5");
  detail::SceneSpec sc;
  sc.side = side;
  sc.has_body = false;
  std::vector<double> q0(q.data(), q.data() + 5);
  q0.push_back(h);
  detail::SimModel sim(sc, q0);  // sets the digits at the mimic angles and runs mj_forward
  const mjModel* m = sim.m();
  const mjData* d = sim.d();
  ModelPoints out;
  const int site = mj_name2id(m, mjOBJ_SITE, "hand_point");
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.T_torso_hand.linear()(r, c) = d->site_xmat[9 * site + 3 * r + c];
    out.T_torso_hand.translation()[r] = d->site_xpos[3 * site + r];
  }
  const std::string p = side == kinematics::Side::kRight ? "R" : "L";
  for (const std::string& distal : {p + "Finger13", p + "Finger23", p + "Thumb2"}) {
    const int g = mj_name2id(m, mjOBJ_GEOM, ("hand_" + distal).c_str());
    const int b = m->geom_bodyid[g];
    out.tips.push_back(bodyPose(m, d, b) * Vec3(0.01436, 0.0, 0.0));
  }
  return out;
}

#else  // no MuJoCo

Result<ModelPoints> modelPoints(kinematics::Side, const JointVector&, double) {
  return Result<ModelPoints>::failure(Status::kFailed, kNotBuilt);
}

Result<RehearsalResult> rehearseRun(const std::string&, const RehearsalOptions&, const RehearsalLimits&) {
  return Result<RehearsalResult>::failure(Status::kFailed, kNotBuilt);
}
Result<HoldingTorques> holdingTorques(kinematics::Side, const JointVector&, double) {
  return Result<HoldingTorques>::failure(Status::kFailed, kNotBuilt);
}

#endif

}  // namespace naograsp::physics
