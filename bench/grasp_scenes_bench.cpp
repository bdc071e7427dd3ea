// Benchmark, not examples (issue #25 item 7): the candidates-mode grasp run over randomized simulated
// scenes, judged by an independent brute-force oracle on the TRUE solids (bench/grasp_oracle.*).
//
// For each seed: a scene (box or cylinder 2-12 cm wide, 3-15 cm tall, any yaw, over and around the right
// arm's reachable region, half of them with an obstacle box near the target, a payload of 0.02-0.6 kg) is
// rendered by the simulator (renderScene: perception is part of the loop) and the run is given the scene's
// true camera pose as the calibration. The oracle decides from the true solids whether a grasp exists (a
// dense grid of top, side and 45-degree grasps; the position IK swept over the elbow yaw with the forearm and
// the closing axis within the same 20-degree cone; FCL of the arm capsules and the hand model's palm and
// digit solids against the true table, obstacle, target and body; OMPL RRTConnect in joint space from the
// start pose to the pre-grasp and from the lift to the place; payload torque against the URDF effort).
// Refusals are classified by their text; an out-of-reach refusal's ALMotion.moveTo is applied (the scene and
// camera moved into the new torso frame, rendered again) and the run repeated. Every trajectory is measured
// against the true solids (the arm's axis, FK of the sent motion every 2 ms): one through a solid fails.
//
//   build/bench/grasp_scenes_bench                       # 80 scenes from seed 1 (a few minutes on 2 cores)
//   build/bench/grasp_scenes_bench --scenes 200 --seed 1 --json /tmp/grasp_scenes.json --list
// Flags: --scenes N, --seed S (first seed), --json FILE, --list (one line per scene), --rrt-time S (the
// oracle's RRTConnect budget per query, default 1.5), --no-moves (skip the re-run after the moves),
// --reach-map (only the oracle's map of where a 40 x 80 mm can is feasible: F feasible, . out of reach,
// x no free approach; rows x 0.10-0.40 m, columns y -0.40-0.10 m, 2 cm steps), --approach-distance M (the
// run's and the oracle's approach_distance_m, for diagnosis), --rehearse APP (each trajectory's scene run again
// as a user would, `APP grasp`, and rehearsed in MuJoCo with the scene's payload: the grasp-tier pass rate).
// The oracle's hand rule (grasp_oracle.cpp): the object's centre between thumb and fingers at the hand
// model's graspCenter(closingFor(width)), or deeper (up to 5 mm short of the open fingertips) for side and
// 45-degree grasps; on the final approach and at the grasp the open digits straddle the target (only the
// palm, which may press 3 mm into it, and the arm meet it); before that everything keeps 3 mm from every
// solid (1 mm hand-target); the held object (1 mm smaller) is checked from the grasp to the place.
// Goals (issue #25): >= 95 % of oracle-feasible scenes get a checked trajectory, none for an infeasible one,
// every refusal names its cause, >= 90 % of out-of-reach refusals plan after the suggested move.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <unistd.h>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "grasp_oracle.hpp"
#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/core/timer.hpp"
#include "naograsp/grasp/grasp_config.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/perception/simulate.hpp"
#include "naograsp/physics/rehearsal.hpp"
#include "naograsp/workflow/grasp_run.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/grasp/hand_model.hpp"

namespace {

using namespace naograsp;
namespace bg = naograsp::benchgrasp;

std::string repo(const std::string& rel) { return std::string(NAOGRASP_SOURCE_DIR) + "/" + rel; }

/// What a run's refusal says it is, from its text.
std::string classify(const std::string& msg) {
  auto has = [&](const char* s) { return msg.find(s) != std::string::npos; };
  if (has("perception:")) return "perception";
  if (has("out of reach from here: ALMotion.moveTo(")) return "out_of_reach_move";
  if (has("payload") && has("kg needs")) return "torque";
  if (has("narrowest graspable extent") || has("the fingers hold")) return "width";
  if (has("out of reach")) return "out_of_reach_no_move";
  if (has("no grasp the arm can make here")) return "approach_cone";
  if (has("IK conversion")) return "ik_conversion";
  if (has("independent trajectory check failed") || has("hand ends")) return "final_check";
  if (has("collision")) return "collision";
  if (has("unreachable") || has("out of the arm's reach")) return "waypoint_unreachable";
  if (has("implausible")) return "implausible_scene";
  return "other";
}

struct RehearsalOutcome {
  bool ran = false, dynamics_pass = false, grasp_pass = false;
  std::string line;
};

struct RunOutcome {
  bool ran = false;
  bool ok = false;
  std::string status;
  std::string reason;  ///< The one-line refusal ("" when ok).
  std::string cls;     ///< classify(reason), "trajectory" when ok.
  double ms = 0;
  bool through_truth = false;  ///< The sent motion passes through a true solid.
  bg::MotionTruth truth;
  std::string chosen;  ///< The chosen candidate ("top"/"side" and its width).
  /// The payload's static torque along the sent keyframes while carried (straight between them, 0.05 rad
  /// steps, as the oracle measures its own motions): the largest |tau| / URDF effort over the joints.
  double torque_ratio = 0;
  RehearsalOutcome rehearsal;  ///< --rehearse: the physics rehearsal of the same run from the command line.
};

/// --rehearse APP: the scenes that get a trajectory are written (capture PCD, the true pose as a calibration
/// file), run again as a user would (APP grasp ... --out) and rehearsed in physics with the scene's payload.
std::string g_rehearse_app;
bool g_why = false;  ///< --why: print a failed run's candidates (diagnosis).
double g_why_az = 1e9;  ///< --why-az DEG: also every candidate whose approach comes from within 10 deg of that world azimuth.

RehearsalOutcome rehearseScene(const perception::Cloud& cloud, const calibration::Similarity& T, double payload_kg,
                               std::uint64_t seed) {
  RehearsalOutcome out;
  if (g_rehearse_app.empty() || !physics::available()) return out;
  char tmpl[] = "/tmp/grasp_scenes_rehearse_XXXXXX";
  const char* dir = mkdtemp(tmpl);
  if (!dir) return out;
  const std::string d = dir;
  perception::savePcd(d + "/scene.pcd", cloud);
  const Eigen::Quaterniond q(T.rotationMatrix());
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "format: naograsp-calibration/1\nT_torso_camera:\n  scale: %.17g\n  translation_m: [%.17g, %.17g, %.17g]\n"
                "  rotation_quaternion_xyzw: [%.17g, %.17g, %.17g, %.17g]\n",
                T.scale, T.translation.x(), T.translation.y(), T.translation.z(), q.x(), q.y(), q.z(), q.w());
  writeFileAtomic(d + "/calib.yaml", buf);
  const std::string cmd = g_rehearse_app + " -q grasp " + d + "/scene.pcd --calib " + d + "/calib.yaml --config " +
                          repo("grasp/grasp.yaml") + " --out " + d + "/run > /dev/null 2>&1";
  if (std::system(cmd.c_str()) == 0) {
    physics::RehearsalOptions ro;
    ro.payload_kg = payload_kg;
    const auto r = physics::rehearseRun(d + "/run", ro);
    if (r.ok()) {
      out.ran = true;
      out.dynamics_pass = r->dynamics_pass;
      out.grasp_pass = r->grasp_pass;
      out.line = physics::rehearsalLine(*r);
    } else {
      out.line = "rehearsal error: " + r.message();
    }
  } else {
    out.line = "the command-line run did not give a trajectory (seed " + std::to_string(seed) + ")";
  }
  std::error_code ec;
  std::filesystem::remove_all(d, ec);
  return out;
}

/// --why: the failed run's candidates as the run checked them, the best aligned of each kind with its reason.
void printWhy(const perception::Cloud& cloud, const calibration::Similarity& T, grasp::GraspConfig config,
              std::uint64_t seed) {
  const auto target = workflow::perceiveTarget(cloud, T, config.perception);
  if (!target) return;
  config.collision.static_boxes.push_back(target->table.box);
  {
    const auto& b = target->table.box;
    const Vec3 c = b.T_torso_box.translation(), e = b.half_extents;
    int part = -1;
    auto geo = config.collision;
    geo.hand_radius_m = std::min(geo.hand_radius_m, 0.015);
    const double d = grasp::armClearance(kinematics::ArmModel::nao(config.side, 4), geo, config.start_joints,
                                         {b}, &part);
    std::fprintf(stderr, "  why: perceived table box centre (%.3f, %.3f, %.3f) half (%.3f, %.3f, %.3f); start arm clearance %.1f mm (part %d)\n",
                 c.x(), c.y(), c.z(), e.x(), e.y(), e.z(), d * 1000, part);
  }
  const auto shape = workflow::targetShape(target->perception, target->box_torso, target->table.normal, cloud, T);
  auto cands = workflow::rankedCandidates(shape, config);
  std::fprintf(stderr, "  why seed %llu: %s, size %.0f x %.0f x %.0f mm\n", static_cast<unsigned long long>(seed),
               shape.reason.c_str(), shape.size_m.x() * 1000, shape.size_m.y() * 1000, shape.size_m.z() * 1000);
  std::sort(cands.begin(), cands.end(), [](const auto& a, const auto& b) { return a.approach_error_rad < b.approach_error_rad; });
  if (g_why_az < 1e8)
    for (const auto& g : cands) {
      const double az = std::atan2(-g.approach.y(), -g.approach.x()) * 180 / M_PI;
      if (g.kind == grasp::GraspCandidate::Kind::kTop || std::abs(std::remainder(az - g_why_az, 360.0)) > 10) continue;
      std::fprintf(stderr, "    near az %.0f: %s #%d h %.0f mm w %.0f mm deeper %.0f mm err %.1f deg: %s\n", az,
                   grasp::toString(g.kind), g.index, g.height_m * 1000, g.width_m * 1000, g.deeper_m * 1000,
                   g.approach_error_rad * 180 / M_PI, g.feasible ? "feasible" : g.reason.c_str());
    }
  for (auto kind : {grasp::GraspCandidate::Kind::kTop, grasp::GraspCandidate::Kind::kSide, grasp::GraspCandidate::Kind::kOblique}) {
    int shown = 0;
    for (const auto& g : cands) {
      if (g.kind != kind || shown >= 4) continue;
      ++shown;
      std::fprintf(stderr, "    %s #%d az %.0f h %.0f mm w %.0f mm deeper %.0f mm err %.1f deg: %s\n", grasp::toString(g.kind),
                   g.index, g.azimuth_rad * 180 / M_PI, g.height_m * 1000, g.width_m * 1000, g.deeper_m * 1000,
                   g.approach_error_rad * 180 / M_PI, g.feasible ? "feasible" : g.reason.c_str());
      if (g.approach_joints.size() == 4 && shown == 1 && kind != grasp::GraspCandidate::Kind::kTop) {
        // The open hand at the grasp state, solid by solid (mm, negative inside the fitted shape).
        const auto arm = kinematics::ArmModel::nao(config.side, 4);
        kinematics::ArmData data(arm);
        kinematics::forwardKinematics(arm, g.approach_joints, data);
        const auto H = data.T_torso_link[int(kinematics::ArmLink::kHand)];
        const auto open = grasp::placed(grasp::HandModel::nao(config.side).approachSolids(), H);
        std::fprintf(stderr, "      at the grasp: object centre in the hand frame (%.1f, %.1f, %.1f) mm; solids:",
                     (H.inverse() * g.contact_point).x() * 1000, (H.inverse() * g.contact_point).y() * 1000,
                     (H.inverse() * g.contact_point).z() * 1000);
        for (int k = 0; k < grasp::kNumPhalanges; ++k) {
          grasp::HandSolids one = open;
          for (int j = 0; j < grasp::kNumPhalanges; ++j)
            if (j != k) one.phalanges[std::size_t(j)] = {Vec3(9, 9, 9), Vec3(9, 9, 9), 0.001};
          one.palm.T_torso_box.translation() = Vec3(9, 9, 9);
          std::fprintf(stderr, " p%d %.1f", k, grasp::handClearance(one, shape) * 1000);
        }
        grasp::HandSolids palm = open;
        for (auto& c : palm.phalanges) c = {Vec3(9, 9, 9), Vec3(9, 9, 9), 0.001};
        std::fprintf(stderr, " palm %.1f\n", grasp::handClearance(palm, shape) * 1000);
      }
    }
  }
}

RunOutcome runOne(const perception::Scene& scene, std::uint64_t seed, const grasp::GraspConfig& config) {
  RunOutcome o;
  Rng rng(seed);
  const auto cap = perception::renderScene(scene, rng);
  const auto T = calibration::Similarity::fromParts(1.0, Mat3(scene.T_torso_camera.linear()),
                                                    Vec3(scene.T_torso_camera.translation()));
  Stopwatch sw;
  auto r = workflow::runGrasp(cap.cloud, T, config);
  o.ms = sw.elapsedMs();
  o.ran = true;
  o.ok = r.ok();
  o.status = toString(r.status());
  if (!r.ok()) {
    o.reason = r.message();
    o.cls = classify(o.reason);
    if (g_why) printWhy(cap.cloud, T, config, seed);
    return o;
  }
  o.cls = "trajectory";
  o.rehearsal = rehearseScene(cap.cloud, T, config.grasp.payload_kg, seed);
  o.truth = bg::measureSentMotion(*r, scene);
  o.through_truth = o.truth.passesThrough();
  {
    const auto arm = kinematics::ArmModel::nao(config.side, 4);
    const JointVector effort = kinematics::effortLimits(arm);
    const auto& tr = r->trajectory;
    for (std::size_t k = 1; k < tr.size(); ++k) {
      if (!(k < tr.carrying.size() && tr.carrying[k] && tr.carrying[k - 1])) continue;
      const JointVector& a = tr.joints[k - 1];
      const JointVector& b = tr.joints[k];
      const int n = std::max(1, int(std::ceil((b - a).cwiseAbs().maxCoeff() / 0.05)));
      for (int i = 0; i <= n; ++i) {
        const JointVector tau = kinematics::gravityTorques(arm, a + (b - a) * (double(i) / n), config.grasp.payload_kg);
        for (int j = 0; j < arm.dof(); ++j) o.torque_ratio = std::max(o.torque_ratio, std::abs(tau[j]) / effort[j]);
      }
    }
  }
  if (r->chosen >= 0) {
    const auto& c = r->candidates[std::size_t(r->chosen)];
    o.chosen = std::string(grasp::toString(c.kind)) + " " + std::to_string(std::lround(c.width_m * 1000)) + " mm" +
               (c.deeper_m > 0 ? ", " + std::to_string(std::lround(c.deeper_m * 1000)) + " mm farther out" : "");
  }
  return o;
}

bool parseMove(const std::string& msg, double& dx, double& dy, double& dth) {
  const auto at = msg.find("ALMotion.moveTo(");
  if (at == std::string::npos) return false;
  return std::sscanf(msg.c_str() + at, "ALMotion.moveTo(%lf, %lf, %lf)", &dx, &dy, &dth) == 3;
}

struct Record {
  bg::BenchScene scene;
  bg::OracleResult oracle;
  RunOutcome run;
  bool moved = false;
  double dx = 0, dy = 0, dth = 0;
  bg::OracleResult oracle_after;
  RunOutcome after;
  RunOutcome after_walk;  ///< After the move missed as NAO's walk does (up to 2 cm each way and 3 deg).
};

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = q * double(v.size() - 1);
  const std::size_t i = std::size_t(pos);
  const double f = pos - double(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

std::string jsonEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\', o += c;
    else if (c == '\n') o += "\\n";
    else if (static_cast<unsigned char>(c) < 0x20) o += ' ';
    else o += c;
  }
  return o;
}

std::string pct(int a, int b) {
  if (b == 0) return "n/a";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f %%", 100.0 * a / b);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  int n_scenes = 80;
  std::uint64_t seed0 = 1;
  std::string json_path;
  bool list = false, moves = true, reach_map = false;
  double approach_override = 0;
  int azimuths = 0, heights = 0;
  std::vector<std::uint64_t> only_seeds;
  bg::OracleParams op;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "grasp_scenes_bench: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--scenes") n_scenes = std::atoi(next().c_str());
    else if (a == "--seed") seed0 = std::strtoull(next().c_str(), nullptr, 10);
    else if (a == "--json") json_path = next();
    else if (a == "--list") list = true;
    else if (a == "--no-moves") moves = false;
    else if (a == "--reach-map") reach_map = true;
    else if (a == "--approach-distance") approach_override = std::atof(next().c_str());
    else if (a == "--rrt-time") op.rrt_time_s = std::atof(next().c_str());
    else if (a == "--rehearse") g_rehearse_app = next();
    else if (a == "--why") g_why = true;
    else if (a == "--why-az") g_why = true, g_why_az = std::atof(next().c_str());
    else if (a == "--azimuths") azimuths = std::atoi(next().c_str());
    else if (a == "--heights") heights = std::atoi(next().c_str());
    else if (a == "--seeds") {
      // A comma-separated list of scene seeds (instead of --scenes/--seed), for diagnosis.
      std::string list = next();
      for (std::size_t p = 0; p < list.size();) {
        const std::size_t q = std::min(list.find(',', p), list.size());
        only_seeds.push_back(std::strtoull(list.substr(p, q - p).c_str(), nullptr, 10));
        p = q + 1;
      }
    } else {
      std::fprintf(stderr,
                   "grasp_scenes_bench: unknown option %s (--scenes N, --seed S, --json FILE, --list, --no-moves, "
                   "--rrt-time S, --rehearse APP, --azimuths N, --heights N, --seeds A,B,...)\n",
                   a.c_str());
      return 2;
    }
  }
  if (n_scenes <= 0) {
    std::fprintf(stderr, "grasp_scenes_bench: --scenes must be positive\n");
    return 2;
  }
  auto config = grasp::loadGraspConfig(repo("grasp/grasp.yaml"));
  if (reach_map) {
    // Where a 40 x 80 mm can is feasible for the oracle (F), out of reach (.), blocked (x): x rows, y columns.
    for (double x = 0.10; x <= 0.40 + 1e-9; x += 0.02) {
      std::printf("x %.2f  ", x);
      for (double y = -0.40; y <= 0.10 + 1e-9; y += 0.02) {
        auto b = bg::makeScene(1, config.start_joints);
        auto& t = b.scene.objects[1];
        b.scene.objects.resize(2);
        t.shape = perception::Shape::kCylinder;
        t.size_m = Vec3(0.04, 0.04, 0.08);
        t.T_torso_object = Pose::Identity();
        t.T_torso_object.translation() = Vec3(x, y, -0.02 + 0.04);
        const auto o = bg::runOracle(b.scene, 0.05, config.start_joints, op);
        std::putchar(o.verdict == bg::Verdict::kFeasible ? 'F' : o.verdict == bg::Verdict::kOutOfReach ? '.' : 'x');
      }
      std::putchar('\n');
    }
    return 0;
  }
  config.grasp.mode = grasp::GraspMode::kCandidates;
  config.place_on_table = true;
  config.planner.time_s = 30.0;  // the iteration budget decides (a safety cap only, as the tests set it)
  if (approach_override > 0) config.approach_distance_m = approach_override;  // for diagnosis (--approach-distance)
  if (azimuths > 0) config.grasp.azimuths = azimuths;  // for diagnosis: the run's candidate grid
  if (heights > 0) config.grasp.heights = heights;
  if (!only_seeds.empty()) n_scenes = int(only_seeds.size());
  op.place_m = Vec3(config.place_m.x(), config.place_m.y(), 0);
  op.place_clearance_m = config.place_clearance_m;
  op.approach_distance_m = config.approach_distance_m;
  op.lift_height_m = config.lift_height_m;
  op.cone_rad = config.grasp.approach_cone_rad;

  std::vector<Record> recs;
  Stopwatch total;
  for (int k = 0; k < n_scenes; ++k) {
    Record rec;
    const std::uint64_t seed = only_seeds.empty() ? seed0 + std::uint64_t(k) : only_seeds[std::size_t(k)];
    rec.scene = bg::makeScene(seed, config.start_joints);
    rec.oracle = bg::runOracle(rec.scene.scene, rec.scene.payload_kg, config.start_joints, op);
    auto cfg = config;
    cfg.grasp.payload_kg = rec.scene.payload_kg;
    rec.run = runOne(rec.scene.scene, seed, cfg);
    if (moves && !rec.run.ok && parseMove(rec.run.reason, rec.dx, rec.dy, rec.dth)) {
      rec.moved = true;
      const auto moved = bg::moveScene(rec.scene.scene, rec.dx, rec.dy, rec.dth);
      rec.oracle_after = bg::runOracle(moved, rec.scene.payload_kg, config.start_joints, op);
      rec.after = runOne(moved, seed, cfg);
      // NAO's walk misses its target by a few centimetres: the same move with an error drawn per scene.
      Rng walk(seed * 7919 + 17);
      const double ex = walk.uniform(-0.02, 0.02), ey = walk.uniform(-0.02, 0.02),
                   et = walk.uniform(-degToRad(3), degToRad(3));
      rec.after_walk = runOne(bg::moveScene(rec.scene.scene, rec.dx + ex, rec.dy + ey, rec.dth + et), seed, cfg);
    }
    std::fprintf(stderr, "[%d/%d] seed %llu: oracle %s (%.0f ms), run %s (%.0f ms)%s\n", k + 1, n_scenes,
                 static_cast<unsigned long long>(seed), bg::toString(rec.oracle.verdict), rec.oracle.ms,
                 rec.run.cls.c_str(), rec.run.ms,
                 rec.moved ? (std::string(", after the move ") + rec.after.cls).c_str() : "");
    recs.push_back(std::move(rec));
  }
  const double total_s = total.elapsedS();

  // ---- Summary.
  std::map<std::string, int> verdicts, refusals;
  std::map<std::string, std::map<std::string, int>> cross;
  int feasible = 0, feasible_traj = 0, infeasible_traj = 0, infeasible_wide_heavy_traj = 0, unnamed = 0,
      refused = 0, through = 0, digits_in = 0, traj = 0, moves_n = 0, moves_plan = 0, moves_oracle_ok = 0, moves_plan_of_ok = 0,
      oracle_oor = 0, oor_with_move = 0, feasible_ts = 0, feasible_ts_traj = 0, walk_plan = 0;
  std::vector<double> run_ms, oracle_ms, after_ms;
  for (const auto& r : recs) {
    const std::string v = bg::toString(r.oracle.verdict);
    ++verdicts[v];
    const bool good = r.run.ok && !r.run.through_truth;
    ++cross[v][r.run.ok ? (r.run.through_truth ? "trajectory_through_truth" : "trajectory") : r.run.cls];
    run_ms.push_back(r.run.ms);
    oracle_ms.push_back(r.oracle.ms);
    if (r.run.ok) {
      ++traj;
      if (r.run.through_truth) ++through;
      if (r.run.truth.digits_final_approach_m < 0) ++digits_in;
    } else {
      ++refused;
      ++refusals[r.run.cls];
      if (r.run.cls == "other") ++unnamed;
    }
    if (r.oracle.verdict == bg::Verdict::kFeasible) {
      ++feasible;
      if (good) ++feasible_traj;
      if (r.oracle.grasp_kind != "oblique") {
        ++feasible_ts;
        if (good) ++feasible_ts_traj;
      }
    } else if (r.run.ok) {
      ++infeasible_traj;
      if (r.oracle.verdict == bg::Verdict::kTooWide || r.oracle.verdict == bg::Verdict::kTooHeavy ||
          r.oracle.verdict == bg::Verdict::kTooNarrow)
        ++infeasible_wide_heavy_traj;
    }
    if (r.oracle.verdict == bg::Verdict::kOutOfReach) {
      ++oracle_oor;
      if (r.moved) ++oor_with_move;
    }
    if (r.moved) {
      ++moves_n;
      after_ms.push_back(r.after.ms);
      const bool ok_after = r.after.ok && !r.after.through_truth;
      if (ok_after) ++moves_plan;
      if (r.after_walk.ok && !r.after_walk.through_truth) ++walk_plan;
      if (r.oracle_after.verdict == bg::Verdict::kFeasible) {
        ++moves_oracle_ok;
        if (ok_after) ++moves_plan_of_ok;
      }
    }
  }
  std::ostringstream out;
  char line[512];
  out << "grasp_scenes_bench: " << recs.size() << " scenes from seed " << seed0 << " (" << std::lround(total_s)
      << " s in all)\n";
  out << "oracle verdicts:";
  for (const auto& [k, n] : verdicts) out << " " << k << " " << n << ";";
  out << "\n";
  std::snprintf(line, sizeof line, "  %-62s %d / %d  (%s; goal >= 95 %%)\n",
                "oracle-feasible scenes with a checked trajectory clear of the truth", feasible_traj, feasible,
                pct(feasible_traj, feasible).c_str());
  out << line;
  std::snprintf(line, sizeof line, "  %-62s %d / %d  (%s)\n", "  ... of those feasible by a top or side grasp (the run's kinds)",
                feasible_ts_traj, feasible_ts, pct(feasible_ts_traj, feasible_ts).c_str());
  out << line;
  std::snprintf(line, sizeof line, "  %-62s %d  (of them too wide/narrow/heavy: %d; goal 0)\n",
                "oracle-infeasible scenes that got a trajectory", infeasible_traj, infeasible_wide_heavy_traj);
  out << line;
  std::snprintf(line, sizeof line, "  %-62s %d / %d\n", "trajectories through a true solid (axis inside)", through, traj);
  out << line;
  std::snprintf(line, sizeof line, "  %-62s %d / %d\n", "  ... whose open digits enter the true target on the final approach",
                digits_in, traj);
  out << line;
  std::snprintf(line, sizeof line, "  %-62s %d  (goal 0)\n", "refusals with no named cause", unnamed);
  out << line;
  if (!g_rehearse_app.empty()) {
    int rh = 0, rh_dyn = 0, rh_grasp = 0;
    std::ostringstream lines;
    for (const auto& r : recs)
      for (const RunOutcome* o : {&r.run, &r.after}) {
        if (!o->ok || o->rehearsal.line.empty()) continue;
        lines << "    seed " << r.scene.seed << (o == &r.after ? " (after the move)" : "") << " [" << o->chosen << "]: " << o->rehearsal.line
              << "\n";
        if (!o->rehearsal.ran) continue;
        ++rh;
        rh_dyn += o->rehearsal.dynamics_pass;
        rh_grasp += o->rehearsal.grasp_pass;
      }
    std::snprintf(line, sizeof line, "  %-62s %d; dynamics pass %d, grasp (indicative) pass %d\n",
                  "trajectories rehearsed in physics (MuJoCo, the scene's payload)", rh, rh_dyn, rh_grasp);
    out << line << lines.str();
  }
  out << "  refusals by cause (" << refused << "):";
  for (const auto& [k, n] : refusals) out << " " << k << " " << n << ";";
  out << "\n";
  std::snprintf(line, sizeof line, "  %-62s %d / %d  (%s; goal >= 90 %%)\n",
                "out-of-reach refusals with a move that plan after the move", moves_plan, moves_n,
                pct(moves_plan, moves_n).c_str());
  out << line;
  std::snprintf(line, sizeof line, "  %-62s %d / %d  (%s)\n", "  ... after a walk that misses by up to 2 cm and 3 deg", walk_plan,
                moves_n, pct(walk_plan, moves_n).c_str());
  out << line;
  std::snprintf(line, sizeof line, "  %-62s %d / %d  (%s)\n", "  ... of those the oracle finds feasible after the move",
                moves_plan_of_ok, moves_oracle_ok, pct(moves_plan_of_ok, moves_oracle_ok).c_str());
  out << line;
  std::snprintf(line, sizeof line, "  %-62s %d / %d\n", "oracle out-of-reach scenes whose refusal suggests a move",
                oor_with_move, oracle_oor);
  out << line;
  std::snprintf(line, sizeof line, "  %-62s median %.1f ms, p95 %.1f ms, max %.1f ms\n", "runGrasp per scene (wall)",
                quantile(run_ms, 0.5), quantile(run_ms, 0.95), quantile(run_ms, 1.0));
  out << line;
  if (!after_ms.empty()) {
    std::snprintf(line, sizeof line, "  %-62s median %.1f ms, p95 %.1f ms\n", "runGrasp after the move",
                  quantile(after_ms, 0.5), quantile(after_ms, 0.95));
    out << line;
  }
  std::snprintf(line, sizeof line, "  %-62s median %.0f ms, p95 %.0f ms, max %.0f ms\n", "oracle per scene",
                quantile(oracle_ms, 0.5), quantile(oracle_ms, 0.95), quantile(oracle_ms, 1.0));
  out << line;
  out << "oracle verdict x run outcome:\n";
  for (const auto& [v, m] : cross) {
    out << "  " << v << ":";
    for (const auto& [k, n] : m) out << " " << k << " " << n << ";";
    out << "\n";
  }
  // Findings: what missed a goal, scene by scene.
  out << "findings:\n";
  for (const auto& r : recs) {
    const bool feas = r.oracle.verdict == bg::Verdict::kFeasible;
    const bool good = r.run.ok && !r.run.through_truth;
    std::string what;
    if (feas && !good) what = "FEASIBLE-NOT-PLANNED";
    else if (!feas && r.run.ok) what = "INFEASIBLE-PLANNED";
    else if (r.run.ok && r.run.through_truth) what = "THROUGH-TRUTH";
    else if (!r.run.ok && r.run.cls == "other") what = "UNNAMED";
    else if (r.moved && !(r.after.ok && !r.after.through_truth)) what = "MOVE-DID-NOT-PLAN";
    if (what.empty() && !list) continue;
    out << "  seed " << r.scene.seed << " " << (what.empty() ? "ok" : what) << ": " << r.scene.description << "\n";
    out << "      oracle " << bg::toString(r.oracle.verdict) << ": " << r.oracle.detail << "\n";
    if (r.run.ok) {
      std::snprintf(line, sizeof line,
                    "      run: trajectory (%s), %.0f ms; payload torque along it %.0f %% of effort; truth: target %.1f mm, "
                    "fingers %.1f mm, obstacles %.1f mm, table %.1f mm, open digits on the final approach %.1f mm\n",
                    r.run.chosen.c_str(), r.run.ms, 100 * r.run.torque_ratio, 1000 * r.run.truth.target_before_grasp_m,
                    1000 * r.run.truth.fingers_before_pregrasp_m,
                    r.run.truth.obstacles_m > 1e8 ? -0.0 : 1000 * r.run.truth.obstacles_m, 1000 * r.run.truth.table_m,
                    1000 * r.run.truth.digits_final_approach_m);
      out << line;
    } else {
      out << "      run " << r.run.status << " [" << r.run.cls << "] " << std::lround(r.run.ms) << " ms: " << r.run.reason
          << "\n";
    }
    if (r.moved) {
      out << "      after moveTo(" << r.dx << ", " << r.dy << ", " << r.dth << "): oracle "
          << bg::toString(r.oracle_after.verdict) << "; run "
          << (r.after.ok ? "trajectory" + std::string(r.after.through_truth ? " THROUGH TRUTH" : "")
                         : r.after.status + " [" + r.after.cls + "]: " + r.after.reason)
          << "\n";
    }
  }
  std::fputs(out.str().c_str(), stdout);

  if (!json_path.empty()) {
    std::ostringstream j;
    j << "{\n  \"scenes\": " << recs.size() << ", \"first_seed\": " << seed0 << ", \"oracle_feasible\": " << feasible
      << ", \"feasible_with_trajectory\": " << feasible_traj << ", \"feasible_top_side\": " << feasible_ts
      << ", \"feasible_top_side_with_trajectory\": " << feasible_ts_traj << ", \"infeasible_with_trajectory\": " << infeasible_traj
      << ", \"infeasible_wide_heavy_with_trajectory\": " << infeasible_wide_heavy_traj
      << ", \"trajectories\": " << traj << ", \"through_truth\": " << through << ", \"refusals\": " << refused
      << ", \"unnamed_refusals\": " << unnamed << ", \"moves\": " << moves_n << ", \"moves_planned\": " << moves_plan
      << ", \"moves_oracle_feasible\": " << moves_oracle_ok << ", \"run_ms_median\": " << quantile(run_ms, 0.5)
      << ", \"run_ms_p95\": " << quantile(run_ms, 0.95) << ", \"oracle_ms_median\": " << quantile(oracle_ms, 0.5)
      << ", \"oracle_ms_p95\": " << quantile(oracle_ms, 0.95) << ",\n  \"refusals_by_cause\": {";
    bool first = true;
    for (const auto& [k, n] : refusals) {
      j << (first ? "" : ", ") << "\"" << k << "\": " << n;
      first = false;
    }
    j << "},\n  \"records\": [\n";
    for (std::size_t i = 0; i < recs.size(); ++i) {
      const auto& r = recs[i];
      j << "    {\"seed\": " << r.scene.seed << ", \"scene\": \"" << jsonEscape(r.scene.description)
        << "\", \"payload_kg\": " << r.scene.payload_kg << ", \"obstacle\": " << (r.scene.has_obstacle ? "true" : "false")
        << ", \"oracle\": \"" << bg::toString(r.oracle.verdict) << "\", \"oracle_detail\": \""
        << jsonEscape(r.oracle.detail) << "\", \"oracle_ms\": " << r.oracle.ms << ", \"run_ok\": "
        << (r.run.ok ? "true" : "false") << ", \"run_status\": \"" << r.run.status << "\", \"run_class\": \""
        << r.run.cls << "\", \"run_reason\": \"" << jsonEscape(r.run.reason) << "\", \"run_ms\": " << r.run.ms
        << ", \"through_truth\": " << (r.run.through_truth ? "true" : "false");
      if (r.moved)
        j << ", \"move\": [" << r.dx << ", " << r.dy << ", " << r.dth << "], \"oracle_after\": \""
          << bg::toString(r.oracle_after.verdict) << "\", \"after_ok\": " << (r.after.ok ? "true" : "false")
          << ", \"after_class\": \"" << r.after.cls << "\", \"after_reason\": \"" << jsonEscape(r.after.reason) << "\"";
      j << "}" << (i + 1 < recs.size() ? "," : "") << "\n";
    }
    j << "  ]\n}\n";
    writeFileAtomic(json_path, j.str());
  }
  return 0;
}
