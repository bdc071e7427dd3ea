// naograsp map: an OctoMap occupancy map (.bt, opens in octovis) from one or more Kinect captures placed in
// the torso frame by a calibration, with the grasp target and the robot's own arm left out.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "app_common.hpp"
#include "naograsp/core/output_set.hpp"
#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/timer.hpp"
#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/mapping/arm_collision.hpp"
#include "naograsp/mapping/occupancy_map.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/perception/pipeline.hpp"
#include "naograsp/core/validate.hpp"
#include "naograsp/workflow/map_from_captures.hpp"

namespace naograsp::app {

namespace {

struct MapArgs {
  std::vector<std::string> captures;
  std::string calib;
  bool allow_rejected_calib = false;
  std::string config;
  std::string perception_config;
  std::string arm = "right";
  std::vector<double> joints_deg;
  std::vector<double> target_box;
  double resolution_m = std::numeric_limits<double>::quiet_NaN();
  std::string method = "fast";
  bool exclude_target = false;
  std::string out;
  bool json = false;
};

nlohmann::json boundsJson(const Vec3& lo, const Vec3& hi) { return {{"min_m", toJson(lo)}, {"max_m", toJson(hi)}}; }

nlohmann::json reportJson(const MapArgs& a, const workflow::MapFromCapturesInput& in, const workflow::MapFromCaptures& m,
                          const calibration::UsableCalibration& calib, double total_ms);

/// The JSON report map writes beside its .bt (X.bt -> X.json).
std::string sidecarPath(const std::string& out) { return std::filesystem::path(out).replace_extension(".json").string(); }

/// True when `text` is a report `naograsp map` wrote: a JSON object with the keys reportJson always writes.
bool isMapReport(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  return j.is_object() && j.contains("captures") && j["captures"].is_array() && j.contains("occupied_voxels") &&
         j.contains("sensor_origin_m") && j.contains("resolution_m");
}

/// Before any work: the .bt and its .json neither overwrite an input (captures, --calib, --config,
/// --perception) nor are read-only, and an existing .json is replaced only when it is an earlier map report
/// (a file of the same name the user keeps for something else is refused).
void requireMapOutputsSafe(const MapArgs& a) {
  if (a.out.empty()) return;
  const std::string json_path = sidecarPath(a.out);
  std::vector<NamedPath> inputs;
  for (const auto& c : a.captures) inputs.push_back({"capture", c});
  inputs.push_back({"--calib", a.calib});
  inputs.push_back({"--config", a.config});
  inputs.push_back({"--perception", a.perception_config});
  const NamedPath report{"--out", json_path, "the report beside the map"};
  requireOutputsSafe(inputs, {{"--out", a.out}, report});
  checkOutputTarget(a.out);
  checkOutputTarget(json_path);
  std::error_code ec;
  if (!std::filesystem::exists(json_path, ec)) return;
  bool ours = false;
  try {
    ours = std::filesystem::file_size(json_path, ec) < (64u << 20) && isMapReport(readFile(json_path));
  } catch (const IoError&) {
    ours = false;
  }
  if (!ours)
    badOption("--out", "'" + printableLine(json_path, 300) + "' (the report beside the map) exists and was not written "
                       "by naograsp map (not a map report); refusing to replace it (move it, or choose another --out)");
}

int runMap(const MapArgs& a) {
  Stopwatch total;
  // ---- Everything is read and checked before anything is written.
  workflow::MapFromCapturesInput in;
  in.captures = a.captures;
  if (!a.config.empty()) {
    in.map = mapping::loadMapConfig(a.config);
    in.map_source = a.config;
  }
  if (!std::isnan(a.resolution_m)) {
    requireFinite("--resolution", {a.resolution_m});
    in.map.resolution_m = a.resolution_m;
  }
  in.map.validate(a.config.empty() ? "option --resolution" : a.config);
  if (!tryParseEnum(a.method, in.method))
    badOption("--method", "'" + a.method + "' (must be " + enumChoices<mapping::InsertMethod>() + ")");
  if (!a.out.empty()) {
    const std::filesystem::path p(a.out);
    if (p.extension() != ".bt") badOption("--out", "'" + a.out + "' must end in .bt");
    const auto dir = p.parent_path();
    if (!dir.empty() && !std::filesystem::is_directory(dir)) badOption("--out", "folder '" + dir.string() + "' does not exist");
  }
  requireMapOutputsSafe(a);
  if (!a.perception_config.empty() && !a.exclude_target) badOption("--perception", "only used with --exclude-target");
  requireFinite("--target-box", a.target_box);
  requireFinite("--joints-deg", a.joints_deg);
  const auto calib = loadCalibOption(a.calib, a.allow_rejected_calib);
  in.T_torso_camera = calib.T_torso_camera;
  in.exclude_target = a.exclude_target;
  if (!a.perception_config.empty()) in.perception = perception::loadPerceptionConfig(a.perception_config);
  if (!a.target_box.empty()) {
    const auto& b = a.target_box;
    for (int i = 3; i < 6; ++i)
      if (b[i] <= 0) badOption("--target-box", "size " + std::to_string(i - 2) + " = " + fmtNumber(b[i]) + " (must be > 0)");
    mapping::Box box;
    box.T_torso_box.translation() = Vec3(b[0], b[1], b[2]);
    box.half_extents = Vec3(b[3], b[4], b[5]) / 2;
    in.exclude_boxes.push_back(box);
  }
  if (!a.joints_deg.empty()) {
    try {
      in.side = kinematics::parseSide(a.arm, "option --arm");
    } catch (const ConfigError&) {
      badOption("--arm", "unknown arm '" + a.arm + "' (must be right or left)");
    }
    const auto arm = kinematics::ArmModel::nao(in.side, static_cast<int>(a.joints_deg.size()));
    JointVector q(arm.dof());
    for (int i = 0; i < arm.dof(); ++i) q[i] = degToRad(a.joints_deg[i]);
    if (!arm.withinLimits(q, 1e-9)) badOption("--joints-deg", "outside the " + a.arm + " arm's joint limits");
    in.arm_joints = q;
  }
  // SIGINT/SIGTERM: a map of part of the captures would silently lack obstacles: nothing is written.
  installStopHandlers();
  auto built = workflow::buildMapFromCaptures(in, [] { return g_stop_requested.load(); });
  if (!built)
    throw CommandError(built.status() == Status::kCancelled ? kExitInterrupted : kExitBadInput,
                       built.message() + (built.status() == Status::kCancelled ? "; nothing written" : ""));
  const nlohmann::json j = reportJson(a, in, *built, calib, total.elapsedMs());
  // The .bt and its .json as one set: both written in full before either is renamed into place, and only
  // after stdout took the results (if it cannot, nothing is written).
  PendingFiles files;
  if (!a.out.empty()) {
    files.writeVia(a.out, [&](const std::string& tmp) { return built->map->writeBinaryTo(tmp); });
    files.write(sidecarPath(a.out), jsonText(j));
  }
  if (a.json) {
    printJson(j);
  } else {
    const auto sum = built->map->summary();
    std::printf("map: %zu capture(s), resolution %.3f m, %zu occupied / %zu free voxels, insert %.1f ms%s%s\n",
                built->captures.size(), sum.resolution_m, sum.occupied_voxels, sum.free_voxels, built->insert_ms,
                a.out.empty() ? "" : ", wrote ", a.out.c_str());
  }
  requireStdoutWritten();
  files.commit();
  return kExitOk;
}

nlohmann::json reportJson(const MapArgs& a, const workflow::MapFromCapturesInput& in, const workflow::MapFromCaptures& m,
                          const calibration::UsableCalibration& calib, double total_ms) {
  nlohmann::json jscans = nlohmann::json::array();
  for (const auto& s : m.captures) {
    jscans.push_back({{"path", s.path}, {"points", s.points}, {"finite_points", s.finite},
                      {"target_points", s.target_points}, {"excluded_points", s.excluded},
                      {"inserted_points", s.inserted}, {"hit_voxels", s.hit_voxels}, {"insert_ms", s.insert_ms}});
    if (s.arm_checked)
      jscans.back()["arm"] = {{"seen", s.arm_seen}, {"left_out", s.arm_seen}, {"evidence", s.arm_summary}};
  }
  const mapping::MapSummary sum = m.map->summary();
  const auto& cfg = in.map;
  nlohmann::json j = {
      {"captures", jscans},
      {"resolution_m", sum.resolution_m},
      {"method", a.method},
      {"occupied_leaves", sum.occupied_leaves},
      {"free_leaves", sum.free_leaves},
      {"occupied_voxels", sum.occupied_voxels},
      {"free_voxels", sum.free_voxels},
      {"nodes", sum.nodes},
      {"memory_bytes", sum.memory_bytes},
      {"bounds", boundsJson(sum.min_m, sum.max_m)},
      {"occupied_bounds", boundsJson(sum.occupied_min_m, sum.occupied_max_m)},
      {"sensor_origin_m", toJson(in.T_torso_camera.translation)},
      {"config",
       {{"resolution_m", cfg.resolution_m}, {"max_range_m", cfg.max_range_m}, {"prob_hit", cfg.prob_hit},
        {"prob_miss", cfg.prob_miss}, {"clamp_min", cfg.clamp_min}, {"clamp_max", cfg.clamp_max},
        {"occupancy_threshold", cfg.occupancy_threshold}, {"exclude_margin_m", cfg.exclude_margin_m},
        {"calib", a.calib}, {"exclude_target", a.exclude_target}}},
  };
  j["calibration"] = calibrationJson(calib);
  if (!a.out.empty()) j["out"] = a.out;
  j["timing_ms"] = {{"load_and_filter", m.load_ms}, {"insert", m.insert_ms}, {"total", total_ms}};
  return j;
}

}  // namespace

void register_map(CLI::App& root) {
  auto a = std::make_shared<MapArgs>();
  CLI::App* sub = root.add_subcommand(
      "map", "Occupancy map: captures -> torso frame (calibration) -> OctoMap .bt, target and own arm left out");
  sub->add_option("captures", a->captures, "PCD captures (camera optical frame); several are fused")->required();
  sub->add_option("--calib", a->calib, "calibration YAML with T_torso_camera (naograsp calibrate --out)")->required();
  addAllowRejectedCalib(sub, a->allow_rejected_calib);
  sub->add_option("--config", a->config, "map YAML: resolution_m, max_range_m, prob_hit, prob_miss, clamp_min, "
                                         "clamp_max, occupancy_threshold, exclude_margin_m");
  sub->add_option("--resolution", a->resolution_m, "leaf size in metres (overrides the config; default 0.01)");
  sub->add_flag("--exclude-target", a->exclude_target,
                "run the perception pipeline on each capture and leave the target's points and box out");
  sub->add_option("--perception", a->perception_config, "perception YAML for --exclude-target");
  sub->add_option("--target-box", a->target_box,
                  "leave out an axis-aligned torso-frame box: cx cy cz sx sy sz (centre and size, metres)")
      ->expected(6);
  sub->add_option("--joints-deg", a->joints_deg,
                  "joint angles (deg) of the arm at capture time: its points (capsules + margin) are left out")
      ->expected(4, 5);
  sub->add_option("--arm", a->arm, "arm for --joints-deg: right or left")->capture_default_str();
  sub->add_option("--method", a->method, "ray casting: fast (ours) or stock (OctoMap insertPointCloud)")
      ->capture_default_str();
  sub->add_option("--out", a->out,
                  "write the map here (.bt) and a JSON report beside it (.json; an existing .json that is not a map "
                  "report is refused)");
  sub->add_flag("--json", a->json, "print the report as JSON on stdout");

  describeCommand(sub,
                  {{"naograsp map clouds/grasp_obstacle.pcd --calib calib/calib.yaml --exclude-target --out map.bt",
                    "occupancy map of the bundled obstacle scene without the target (map.bt and map.json)"}},
                  {kExitOk, kExitFailure, kExitBadInput, kExitInterrupted});
  setCommand(sub, "map", [a]() { return runMap(*a); });
}

}  // namespace naograsp::app
