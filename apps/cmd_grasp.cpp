// naograsp grasp: the main job. Capture -> target -> torso frame -> map -> planned, IK-converted, timed
// arm trajectory for NAOqi, with a report, a picture and a PLY of the scene. All outputs are computed first
// and then written atomically; a failed run writes nothing.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "app_common.hpp"
#include "naograsp/core/output_set.hpp"
#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/validate.hpp"
#include "naograsp/workflow/grasp_run.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/perception/pcd_io.hpp"

namespace naograsp::app {
namespace {

using nlohmann::json;

struct GraspOptions {
  std::string capture, calib, config, out;
  std::vector<double> joints_deg, capture_joints_deg;
  bool json = false, allow_rejected_calib = false;
  int seed = -1;
};

json boxJson(const mapping::Box& b) {
  return {{"center_m", toJson(Vec3(b.T_torso_box.translation()))},
          {"axes", toJsonRowMajor(b.T_torso_box.linear())},
          {"size_m", toJson(Vec3(2.0 * b.half_extents))}};
}

json reportJson(const GraspOptions& o, const grasp::GraspConfig& c, const workflow::GraspRun& r,
               const calibration::UsableCalibration& calib, const workflow::RobotState& current) {
  json j;
  j["inputs"] = {{"capture", o.capture}, {"calib", o.calib}, {"config", o.config.empty() ? "defaults" : o.config},
                 {"effective_config", "config.yaml"}};
  j["calibration"] = calibrationJson(calib);
  json cur = {{"arm_deg", json::array()}, {"assumed", r.current_joints_assumed}, {"wrist_yaw_assumed", r.wrist_yaw_assumed}};
  for (Eigen::Index i = 0; i < r.start_joints.size(); ++i) cur["arm_deg"].push_back(radToDeg(r.start_joints[i]));
  cur["source"] = r.current_joints_assumed
                      ? "assumed: no --joints-deg given, the arm is taken to be at start_joints_deg (capture time)"
                      : "--joints-deg";
  cur["wrist_yaw_deg"] = current.wrist_yaw_rad ? json(radToDeg(*current.wrist_yaw_rad)) : json(nullptr);
  if (r.wrist_yaw_assumed)
    cur["wrist_note"] = "wrist yaw unknown: its first keyframe allows a full-range move, the arm waits for it";
  j["current_joints"] = cur;
  j["held_object"] = {{"attached_at", "p2"}, {"released_at", "p4"},
                      {"box_hand_frame", {{"center_m", toJson(Vec3(r.held.T_hand_object.translation()))},
                                          {"axes", toJsonRowMajor(r.held.T_hand_object.linear())},
                                          {"size_m", toJson(Vec3(2.0 * r.held.half_extents))}}}};
  j["seed"] = c.planner.seed;
  j["arm"] = kinematics::toString(c.side);
  j["planner"] = {{"name", planning::toString(c.planner.kind)}, {"space", grasp::toString(c.planner.space)},
                  {"iterations", c.planner.iterations}, {"time_s", c.planner.time_s}};
  j["target"] = {{"center_camera_m", toJson(r.target_center_camera)},
                 {"center_torso_m", toJson(r.target_center_torso)},
                 {"centroid_torso_m", toJson(r.target_centroid_torso)},
                 {"points", r.perception.target.indices.size()},
                 {"box_torso", boxJson(r.target_box_torso)}};
  const auto ms = r.map->summary();
  j["map"] = {{"resolution_m", ms.resolution_m}, {"points_inserted", r.map_points},
              {"points_excluded", r.excluded_points}, {"occupied_voxels", ms.occupied_voxels},
              {"free_voxels", ms.free_voxels}};
  j["reach_distance_m"] = r.reach_distance_m;
  json wps = json::array();
  for (const auto& w : r.waypoints) wps.push_back({{"label", w.label}, {"position_m", toJson(w.position)}});
  j["waypoints"] = wps;
  json segs = json::array();
  for (const auto& s : r.segments) {
    json sj = {{"from", s.from}, {"to", s.to}, {"straight_free", s.straight_free}, {"planned", s.planned},
               {"hand_path_points", s.hand_path.size()}, {"length_m", s.length_m}, {"time_ms", s.time_ms}};
    if (s.planned)
      sj["plan"] = {{"planner", s.planner}, {"status", toString(s.plan.status)}, {"iterations", s.plan.iterations},
                    {"nodes", s.plan.nodes}, {"state_checks", s.plan.state_checks},
                    {"motion_checks", s.plan.motion_checks}, {"time_s", s.plan.time_s},
                    {"first_solution_time_s", s.plan.first_solution_time_s},
                    {"first_solution_cost", s.plan.first_solution_cost}, {"cost", s.plan.cost}};
    segs.push_back(sj);
  }
  j["segments"] = segs;
  j["trajectory"] = {{"keyframes", r.trajectory.size()}, {"duration_s", r.trajectory.duration()},
                     {"velocity_fraction", c.trajectory.velocity_fraction},
                     {"joints", {r.trajectory.wrist_name, r.trajectory.hand_name}},
                     {"sent_motion", "monotone cubic through the keyframes (angleInterpolationBezier control points in "
                                     "trajectory.json; at most 1.5 x the straight speed, no overshoot)"}};
  j["checks"] = {{"within_limits", r.check.within_limits}, {"within_velocity", r.check.within_velocity},
                 {"collision_free", r.check.collision_free}, {"max_velocity_ratio", r.check.max_velocity_ratio},
                 {"max_sent_velocity_ratio", r.check.max_sent_velocity_ratio},
                 {"sent_motion_checked", r.check.sent_motion_checked},
                 {"max_check_spacing_rad", r.check.max_check_spacing_rad}, {"resolution_rad", c.check.resolution_rad},
                 {"exact_checks", r.check.exact_checks}, {"held_object_checked", r.held.attached},
                 {"final_hand_error_m", r.final_hand_error_m},
                 {"final_tolerance_m", c.check.final_tolerance_m}, {"passed", r.check.ok()}};
  json timing = json::object();
  for (const auto& s : r.timing) timing[s.stage] = s.ms;
  j["timing_ms"] = timing;
  j["total_ms"] = r.total_ms;
  j["status"] = "ok";
  return j;
}

// ---- picture: top (x-y) and side (x-z) views --------------------------------------------------------
struct View {
  int axis_u, axis_v;  // torso axes drawn right and up
  double u0, u1, v0, v1;
  cv::Rect rect;
  cv::Point px(const Vec3& p) const {
    const double fu = (p[axis_u] - u0) / (u1 - u0), fv = (p[axis_v] - v0) / (v1 - v0);
    return {rect.x + static_cast<int>(fu * rect.width), rect.y + rect.height - static_cast<int>(fv * rect.height)};
  }
};

std::vector<unsigned char> drawScene(const grasp::GraspConfig& c, const workflow::GraspRun& r) {
  const int W = 560, H = 560, pad = 30;
  cv::Mat img(H + 2 * pad, 2 * W + 3 * pad, CV_8UC3, cv::Scalar(255, 255, 255));
  // Top view: x up the page, y to the left (as seen from above, robot facing up). Side view: x right, z up.
  View top{1, 0, 0.15, -0.35, -0.12, 0.38, cv::Rect(pad, pad, W, H)};
  View side{0, 2, -0.12, 0.38, -0.20, 0.30, cv::Rect(2 * pad + W, pad, W, H)};
  for (const View* v : {&top, &side}) {
    cv::rectangle(img, v->rect, cv::Scalar(0, 0, 0), 1);
    // Voxels shaded by the coordinate the view hides (height from above, depth from the side), nearest
    // to the viewer drawn last and darkest.
    const double cell = r.map->config().resolution_m;
    auto leaves = r.map->occupiedLeaves();
    const int hidden = 3 - v->axis_u - v->axis_v;
    const double sign = hidden == 2 ? 1.0 : -1.0;  // from above: high is near; from the side (-y): low y is near
    std::sort(leaves.begin(), leaves.end(), [&](const auto& a, const auto& b) {
      return sign * a.center[hidden] < sign * b.center[hidden];
    });
    double lo = 1e9, hi = -1e9;
    for (const auto& l : leaves) {
      lo = std::min(lo, sign * l.center[hidden]);
      hi = std::max(hi, sign * l.center[hidden]);
    }
    for (const auto& leaf : leaves) {
      const double h = 0.5 * std::max(leaf.size_m, cell);
      const double f = hi > lo ? (sign * leaf.center[hidden] - lo) / (hi - lo) : 0.0;
      const int g = static_cast<int>(215 - 150 * f);
      const cv::Point a = v->px(leaf.center - Vec3::Constant(h)), b = v->px(leaf.center + Vec3::Constant(h));
      cv::rectangle(img, cv::Rect(cv::Point(std::min(a.x, b.x), std::min(a.y, b.y)),
                                  cv::Point(std::max(a.x, b.x), std::max(a.y, b.y))) & v->rect,
                    cv::Scalar(g, g, g), cv::FILLED);
    }
    // Target box (its 8 corners' hull).
    std::vector<cv::Point> corners;
    for (int k = 0; k < 8; ++k) {
      const Vec3 s((k & 1) ? 1 : -1, (k & 2) ? 1 : -1, (k & 4) ? 1 : -1);
      corners.push_back(v->px(r.target_box_torso.T_torso_box * Vec3(s.cwiseProduct(r.target_box_torso.half_extents))));
    }
    std::vector<cv::Point> hull;
    cv::convexHull(corners, hull);
    cv::fillConvexPoly(img, hull, cv::Scalar(60, 60, 220));
    // Straight p0 -> p1 for comparison (dashed), arm poses, then the hand path.
    const Vec3 p0 = r.waypoints[0].position, p1 = r.waypoints[1].position;
    for (int k = 0; k < 20; k += 2)
      cv::line(img, v->px(p0 + (p1 - p0) * (k / 20.0)), v->px(p0 + (p1 - p0) * ((k + 1) / 20.0)),
               cv::Scalar(0, 140, 255), 1, cv::LINE_AA);
    const auto arm = kinematics::ArmModel::nao(c.side, 4);
    kinematics::ArmData data(arm);
    const std::size_t stride = std::max<std::size_t>(1, r.trajectory.size() / 12);
    for (std::size_t k = 0; k < r.trajectory.size(); k += stride) {
      kinematics::forwardKinematics(arm, r.trajectory.joints[k], data);
      const Vec3 sh = arm.shoulderPosition();
      const Vec3 el = data.T_torso_link[1].translation(), wr = data.T_torso_link[2].translation(),
                 ha = data.T_torso_link[3].translation();
      cv::line(img, v->px(sh), v->px(el), cv::Scalar(90, 170, 90), 2, cv::LINE_AA);
      cv::line(img, v->px(el), v->px(wr), cv::Scalar(90, 170, 90), 2, cv::LINE_AA);
      cv::line(img, v->px(wr), v->px(ha), cv::Scalar(90, 170, 90), 2, cv::LINE_AA);
    }
    const cv::Scalar seg_colour[] = {{200, 60, 0}, {160, 0, 160}, {0, 120, 200}, {0, 160, 0}};
    for (std::size_t s = 0; s < r.segments.size(); ++s) {
      const auto& hp = r.segments[s].hand_path;
      for (std::size_t i = 1; i < hp.size(); ++i)
        cv::line(img, v->px(hp[i - 1]), v->px(hp[i]), seg_colour[s % 4], 2, cv::LINE_AA);
    }
    for (const auto& w : r.waypoints) {
      cv::circle(img, v->px(w.position), 4, cv::Scalar(0, 0, 0), cv::FILLED);
      cv::putText(img, w.label, v->px(w.position) + cv::Point(5, -5), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                  cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
    cv::circle(img, v->px(arm.shoulderPosition()), 5, cv::Scalar(0, 100, 0), cv::FILLED);
  }
  cv::putText(img, "top view (x up, y left)", {pad + 5, pad + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, "side view (x right, z up)", {2 * pad + W + 5, pad + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1,
              cv::LINE_AA);
  cv::putText(img, "grey: map voxels (darker = nearer the viewer)  red: target  dashed: straight p0-p1  green: arm  lines: hand path",
              {pad, H + 2 * pad - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  std::vector<unsigned char> png;
  cv::imencode(".png", img, png);
  return png;
}

std::string sceneToPly(const workflow::GraspRun& r) {
  const auto leaves = r.map->occupiedLeaves();
  std::vector<Vec3> path;
  for (const auto& s : r.segments)
    for (const auto& p : s.hand_path)
      if (path.empty() || (path.back() - p).norm() > 1e-12) path.push_back(p);
  std::ostringstream s;
  s.precision(7);
  s << "ply\nformat ascii 1.0\ncomment naograsp grasp scene: map voxels (grey), target centre (red), hand path (blue "
       "polyline)\n";
  s << "element vertex " << leaves.size() + 1 + path.size() << "\nproperty float x\nproperty float y\nproperty float z\n"
    << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  s << "element edge " << (path.empty() ? 0 : path.size() - 1) << "\nproperty int vertex1\nproperty int vertex2\n"
    << "end_header\n";
  for (const auto& l : leaves) s << l.center.x() << " " << l.center.y() << " " << l.center.z() << " 160 160 160\n";
  const Vec3& t = r.target_center_torso;
  s << t.x() << " " << t.y() << " " << t.z() << " 220 30 30\n";
  for (const auto& p : path) s << p.x() << " " << p.y() << " " << p.z() << " 30 60 220\n";
  const std::size_t base = leaves.size() + 1;
  for (std::size_t i = 1; i < path.size(); ++i) s << base + i - 1 << " " << base + i << "\n";
  return s.str();
}

/// Writes the output set: every file computed first, then written atomically, report.json last.
json writeOutputs(OutputFolder& folder, const GraspOptions& o, const grasp::GraspConfig& config,
                  const workflow::GraspRun& run, const calibration::UsableCalibration& calib,
                  const workflow::RobotState& current) {
  // Everything is computed before the first file is written.
  const std::string traj_json = grasp::trajectoryToJson(run.trajectory, run.start_joints);
  const std::string traj_csv = grasp::trajectoryToCsv(run.trajectory, run.start_joints);
  const json report = reportJson(o, config, run, calib, current);
  const std::string report_text = jsonText(report);
  const auto png = drawScene(config, run);
  const std::string ply = sceneToPly(run);
  const auto cfg = grasp::toYaml(config);
  // Into the staging folder; published whole by commit() (a full disk or a kill leaves the previous set).
  const auto path = [&](const char* name) { return folder.path(name); };
  writeFileAtomic(path("trajectory.json"), traj_json);
  writeFileAtomic(path("trajectory.csv"), traj_csv);
  writeFileAtomic(path("scene.png"), std::string(png.begin(), png.end()));
  writeFileAtomic(path("scene.ply"), ply);
  // The effective configuration: `naograsp grasp CAPTURE --calib ... --config OUT/config.yaml` repeats the run.
  writeFileAtomic(path("config_perception.yaml"), cfg.perception);
  writeFileAtomic(path("config_map.yaml"), cfg.map);
  writeFileAtomic(path("config_collision.yaml"), cfg.collision);
  writeFileAtomic(path("config.yaml"), cfg.main);
  writeFileAtomic(path("report.json"), report_text);
  folder.commit();
  return report;
}

/// The robot's current state from --joints-deg (4 arm joints, or 5 with the wrist yaw), checked against the limits.
workflow::RobotState currentState(const GraspOptions& o, const kinematics::ArmModel& arm) {
  workflow::RobotState current;
  if (!o.joints_deg.empty()) {
    requireFinite("--joints-deg", o.joints_deg);
    if (o.joints_deg.size() != 4 && o.joints_deg.size() != 5)
      badOption("--joints-deg", "expected 4 arm joint angles (deg), or 5 with the wrist yaw, got " +
                                    std::to_string(o.joints_deg.size()));
    JointVector q(4);
    for (int i = 0; i < 4; ++i) q[i] = degToRad(o.joints_deg[i]);
    for (int i = 0; i < 4; ++i)
      if (!(q[i] >= arm.lowerLimits()[i] - 1e-9 && q[i] <= arm.upperLimits()[i] + 1e-9))
        badOption("--joints-deg", "value " + std::to_string(i + 1) + " = " + fmtNumber(o.joints_deg[i]) +
                                      " deg is outside the " + arm.jointNames()[i] + " limits " +
                                      fmtNumber(radToDeg(arm.lowerLimits()[i])) + ".." +
                                      fmtNumber(radToDeg(arm.upperLimits()[i])) + " deg");
    current.arm = q;
    if (o.joints_deg.size() == 5) {
      const auto arm5 = kinematics::ArmModel::nao(arm.side(), 5);
      const double w = degToRad(o.joints_deg[4]);
      if (!(w >= arm5.lowerLimits()[4] - 1e-9 && w <= arm5.upperLimits()[4] + 1e-9))
        badOption("--joints-deg", "value 5 (wrist yaw) = " + fmtNumber(o.joints_deg[4]) + " deg is outside its limits");
      current.wrist_yaw_rad = w;
    }
  }
  return current;
}

int runGraspCommand(const GraspOptions& o) {
  grasp::GraspConfig config = o.config.empty() ? grasp::defaultGraspConfig() : grasp::loadGraspConfig(o.config);
  const auto arm = kinematics::ArmModel::nao(config.side, 4);
  if (!o.capture_joints_deg.empty()) {
    requireFinite("--capture-joints-deg", o.capture_joints_deg);
    for (int i = 0; i < 4; ++i) config.start_joints[i] = degToRad(o.capture_joints_deg[i]);
    config.validate("option --capture-joints-deg");
  }
  workflow::RobotState current = currentState(o, arm);
  if (o.seed >= 0) config.planner.seed = static_cast<std::uint64_t>(o.seed);
  const auto calib = loadCalibOption(o.calib, o.allow_rejected_calib);
  const auto cloud = perception::loadPcd(o.capture);
  OutputFolder folder(o.out, "grasp");  // refuses a second writer or a foreign folder before the work
  installStopHandlers();
  auto result = workflow::runGrasp(cloud, calib.T_torso_camera, config, current, [] { return g_stop_requested.load(); });
  if (!result.ok()) {
    int code = kExitBadInput;  // not found, unreachable, in collision, refused input: expected failures
    std::string what = result.message();
    switch (result.status()) {
      case Status::kTimeout: code = kExitNoPath; break;
      case Status::kCancelled: code = kExitInterrupted; break;
      case Status::kFailed:
        code = kExitRefused;
        what = "refused, not safe to send: " + what;
        break;
      default: break;
    }
    throw CommandError(code, o.capture + ": " + what + " (nothing written)");
  }
  const auto& run = result.value();
  const json report = writeOutputs(folder, o, config, run, calib, current);
  if (o.json) {
    printJson(report);
  } else {
    std::cout << "target centre (torso): " << run.target_center_torso.transpose() << " m; colour "
              << colourSummary(run.perception, config.perception.color.mode) << "\n";
    if (run.current_joints_assumed)
      std::cout << "current joints: assumed at start_joints_deg (no --joints-deg given)\n";
    for (const auto& s : run.segments)
      std::cout << "  " << s.from << " -> " << s.to << ": "
                << (s.planned ? std::string("planned (") + s.planner + ")" : std::string("straight")) << ", "
                << s.length_m << " m, " << s.time_ms << " ms\n";
    std::cout << "trajectory: " << run.trajectory.size() << " keyframes, " << run.trajectory.duration()
              << " s; checks passed (held object carried p2 -> p4); hand at p2 within "
              << run.final_hand_error_m * 1000.0 << " mm\n"
              << "total " << run.total_ms << " ms; outputs in " << o.out << "/ (trajectory.json, trajectory.csv, "
              << "report.json, config.yaml, scene.png, scene.ply)\n";
  }
  return kExitOk;
}

}  // namespace

void register_grasp(CLI::App& root) {
  auto opts = std::make_shared<GraspOptions>();
  CLI::App* sub = root.add_subcommand("grasp", "Plan a whole grasp run from a capture: timed joint trajectory for NAOqi");
  sub->add_option("capture", opts->capture, "Capture PCD (Kinect optical frame)")->required();
  sub->add_option("--calib", opts->calib, "Calibration YAML (T_torso_camera)")->required();
  sub->add_option("--config", opts->config, "Grasp config YAML (defaults if omitted)");
  sub->add_option("--joints-deg", opts->joints_deg,
                  "The arm's current joints (deg; 4 values, or 5 with the wrist yaw): the trajectory starts with the "
                  "move from here to p0 (default: assumed at the config's start_joints_deg, said in the report)")
      ->expected(4, 5);
  sub->add_option("--capture-joints-deg", opts->capture_joints_deg,
                  "Arm joints at capture time (deg; 4 values; overrides start_joints_deg): p0 and the arm left out of the map")
      ->expected(4);
  addAllowRejectedCalib(sub, opts->allow_rejected_calib);
  sub->add_option("--seed", opts->seed, "Planner seed (overrides the config)")->check(nonNegativeNumber());
  sub->add_option("--out", opts->out, "Output folder")->required();
  sub->add_flag("--json", opts->json, "Print the report as JSON on stdout");
  describeCommand(sub,
                  {{"naograsp grasp clouds/grasp_obstacle.pcd --calib calib/calib.yaml --config grasp/grasp.yaml "
                    "--out grasp_out",
                    "the whole grasp run on the bundled obstacle scene; trajectory.json for NAOqi in grasp_out/"}},
                  {kExitOk, kExitFailure, kExitBadInput, kExitNoPath, kExitRefused, kExitInterrupted});
  setCommand(sub, "grasp", [opts] { return runGraspCommand(*opts); });
}

}  // namespace naograsp::app
