// The rehearsal's outputs: the "rehearsal" object of report.json, the one-line summary, and the writing of
// rehearsal.png and report.json into the run directory as one set.
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/physics/rehearsal.hpp"

namespace naograsp::physics {

namespace {

using nlohmann::json;

double deg(double rad) { return rad * 180.0 / kPi; }

json contactsJson(const std::vector<ContactEvent>& v) {
  json a = json::array();
  for (const auto& e : v)
    a.push_back({{"what", e.what}, {"first_time_s", e.first_time_s}, {"last_time_s", e.last_time_s},
                 {"steps", e.steps}, {"max_depth_m", e.max_depth_m}});
  return a;
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace

std::string rehearsalJson(const RehearsalResult& r) {
  json j;
  j["engine"] = r.engine;
  j["grasp_mode"] = r.grasp_mode;
  j["payload_kg"] = r.payload_kg;
  j["simulated_s"] = r.duration_s;
  j["timestep_s"] = r.timestep_s;
  j["steps"] = r.steps;
  j["wall_ms"] = r.wall_ms;
  j["waypoint_times_s"] = {{"p0", r.waypoint_times_s[0]}, {"p1", r.waypoint_times_s[1]}, {"p2", r.waypoint_times_s[2]},
                           {"p3", r.waypoint_times_s[3]}, {"p4", r.waypoint_times_s[4]}};
  json joints = json::array();
  for (const auto& jr : r.joints)
    joints.push_back({{"name", jr.name}, {"max_tracking_error_deg", deg(jr.max_tracking_error_rad)},
                      {"max_tracking_error_time_s", jr.max_tracking_error_time_s}, {"saturated_s", jr.saturated_s},
                      {"peak_force_Nm", jr.peak_force_Nm}, {"force_range_Nm", jr.force_range_Nm}});
  j["dynamics"] = {{"verdict", r.dynamics_pass ? "pass" : "fail"},
                   {"reason", r.dynamics_reason},
                   {"joints", joints},
                   {"hand_contacts_before_p2", contactsJson(r.hand_contacts_before_grasp)},
                   {"arm_contacts", contactsJson(r.arm_contacts)},
                   {"hand_contacts_after_p2", contactsJson(r.hand_contacts_after_grasp)},
                   {"hand_target_contacts_before_p2", contactsJson(r.hand_target_contacts_before_grasp)},
                   {"limits", {{"max_tracking_error_deg", deg(r.limits.max_tracking_error_rad)},
                               {"max_saturated_s", r.limits.max_saturated_s},
                               {"contacts", "none of the hand with anything but the target before p2, none of the "
                                            "upper arm or forearm at all"},
                               {"joints_judged", "the arm joints and the wrist yaw (the hand's servo pushes against "
                                                 "the object by design)"}}}};
  j["grasp"] = {{"verdict", r.grasp_pass ? "pass" : "fail"},
                {"indicative", true},
                {"note", "indicative: finger contact is modelled with primitives (capsules, a palm box), friction "
                         "and grip torque are stated, not measured"},
                {"reason", r.grasp_reason},
                {"lift_commanded_m", r.lift_commanded_m},
                {"lift_gained_m", r.lift_gained_m},
                {"place_error_m", r.place_error_m},
                {"end_error_m", r.end_error_m},
                {"end_tilt_deg", deg(r.end_tilt_rad)},
                {"slip_m", r.slip_m},
                {"limits", {{"min_lift_share", r.limits.min_lift_share}, {"max_place_error_m", r.limits.max_place_error_m},
                            {"max_end_tilt_deg", deg(r.limits.max_end_tilt_rad)}, {"max_slip_m", r.limits.max_slip_m}}}};
  j["model"] = r.model_notes;
  j["picture"] = "rehearsal.png";
  return j.dump(2);
}

std::string rehearsalLine(const RehearsalResult& r) {
  double worst = 0.0;
  std::string worst_joint;
  double sat = 0.0;
  for (std::size_t i = 0; i + 1 < r.joints.size(); ++i) {
    if (r.joints[i].max_tracking_error_rad >= worst) {
      worst = r.joints[i].max_tracking_error_rad;
      worst_joint = r.joints[i].name;
    }
    sat = std::max(sat, r.joints[i].saturated_s);
  }
  std::string s = "rehearsal (" + r.engine + "): dynamics " + (r.dynamics_pass ? "pass" : "fail") + " (max tracking " +
                  fmt("%.2f", deg(worst)) + " deg " + worst_joint + ", saturated " + fmt("%.3g", sat) + " s, " +
                  std::to_string(r.hand_contacts_before_grasp.size()) + " hand / " +
                  std::to_string(r.arm_contacts.size()) + " arm contacts" +
                  (r.dynamics_pass ? "" : ": " + r.dynamics_reason) + "); grasp (indicative) " +
                  (r.grasp_pass ? "pass" : "fail") + " (lifted " + fmt("%.1f", r.lift_gained_m * 1000) + " of " +
                  fmt("%.1f", r.lift_commanded_m * 1000) + " mm, at p4 " + fmt("%.1f", r.place_error_m * 1000) +
                  " mm off, slip " + fmt("%.1f", r.slip_m * 1000) + " mm, tilt " + fmt("%.1f", deg(r.end_tilt_rad)) +
                  " deg" + (r.grasp_pass ? "" : ": " + r.grasp_reason) + "); " + fmt("%.0f", r.wall_ms) + " ms";
  return s;
}

void writeRehearsal(const std::string& run_dir, const RehearsalResult& r) {
  const std::string rfile = run_dir + "/report.json";
  json report;
  try {
    report = json::parse(readFile(rfile));
  } catch (const json::parse_error& e) {
    throw IoError(rfile + ": not JSON (" + std::string(e.what()) + ")");
  }
  if (!report.is_object()) throw IoError(rfile + ": not a JSON object");
  report["rehearsal"] = json::parse(rehearsalJson(r));
  checkOutputTarget(run_dir + "/rehearsal.png");
  checkOutputTarget(rfile);
  writeFileSetAtomic(run_dir, {{"rehearsal.png", rehearsalPng(r)}, {"report.json", report.dump(2) + "\n"}});
}

}  // namespace naograsp::physics
