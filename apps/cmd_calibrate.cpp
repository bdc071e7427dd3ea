// naograsp calibrate: Kinect-to-robot calibration from common points (issue 4). LTLS (the paper's method),
// refined by Ceres, with the closed-form Umeyama solution reported beside it.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <iostream>
#include <memory>
#include <sstream>

#include "app_common.hpp"
#include "naograsp/calibration/calibrate.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/timer.hpp"

namespace naograsp::app {
namespace {

struct CalibrateArgs {
  std::string pairs;
  std::string captures;
  std::string joints;
  std::string out;
  bool json = false;
  std::string pre_rotation = "optical";
  std::string loss = "huber";
  double loss_scale = 3.0;
  bool no_depth_weights = false;
  bool ltls_only = false;
  double outlier_sigmas = 4.0;
  double accept_rms_m = 0.01;
};

nlohmann::json similarityJson(const calibration::Similarity& T) {
  const Eigen::Quaterniond& q = T.rotation;
  return {{"scale", T.scale},
          {"translation_m", toJson(T.translation)},
          {"rotation_quaternion_xyzw", {q.x(), q.y(), q.z(), q.w()}},
          {"rotation_rpy_rad", toJson(rpyFromRotation(T.rotationMatrix()))}};
}

nlohmann::json summaryJson(const calibration::CalibrationReport& rep, const calibration::PointPairs& pairs,
                           double elapsed_ms, const std::string& out) {
  nlohmann::json j;
  j["status"] = "ok";
  j["T_torso_camera"] = similarityJson(rep.T_torso_camera);
  j["method_chain"] = rep.method_chain;
  j["accepted"] = rep.accepted;
  j["points"] = pairs.size();
  j["residuals"] = {{"rms_m", rep.residuals.rms_m}, {"max_m", rep.residuals.max_m},
                    {"per_point_m", rep.residuals.per_point_m}};
  nlohmann::json rej = nlohmann::json::array();
  if (rep.refine)
    for (const auto& r : rep.refine->rejected)
      rej.push_back({{"index", r.index},
                     {"line", r.index < pairs.line.size() ? pairs.line[r.index] : -1},
                     {"residual_m", r.residual_m},
                     {"threshold_m", r.threshold_m},
                     {"reason", r.reason}});
  j["rejected"] = rej;
  if (rep.refine && rep.refine->std_dev.available) {
    const auto& d = rep.refine->std_dev;
    j["std_dev"] = {{"rotation_rad", toJson(d.rotation_rad)},
                    {"translation_m", toJson(d.translation_m)},
                    {"scale", d.scale},
                    {"sigma0", d.sigma0}};
  } else {
    j["std_dev"] = nullptr;
  }
  j["ltls"] = {{"T_torso_camera", similarityJson(rep.ltls.T_torso_camera)},
               {"iterations", rep.ltls.iterations},
               {"converged", rep.ltls.converged},
               {"rms_m", rep.ltls_residuals.rms_m}};
  j["umeyama"] = {{"T_torso_camera", similarityJson(rep.umeyama)}, {"rms_m", rep.umeyama_residuals.rms_m}};
  j["elapsed_ms"] = elapsed_ms;
  j["out"] = out.empty() ? nlohmann::json(nullptr) : nlohmann::json(out);
  return j;
}

}  // namespace

void register_calibrate(CLI::App& root) {
  auto a = std::make_shared<CalibrateArgs>();
  CLI::App* sub = root.add_subcommand(
      "calibrate", "Kinect-to-robot calibration (T_torso_camera) from common points: LTLS, Ceres, Umeyama beside");
  sub->add_option("--pairs", a->pairs, "CSV of common points: kx,ky,kz,rx,ry,rz[,weight] (m; header required)");
  sub->add_option("--captures", a->captures, "folder of marker captures (not available yet, see --pairs)");
  sub->add_option("--joints", a->joints, "CSV of logged joint angles for --captures");
  sub->add_option("--out", a->out, "write the calibration YAML here (atomically)");
  sub->add_flag("--json", a->json, "print the summary as JSON on stdout");
  sub->add_option("--pre-rotation", a->pre_rotation, "optical (PCL/OpenNI clouds), paper (eq. 2.24) or identity")
      ->capture_default_str();
  sub->add_option("--loss", a->loss, "robust loss of the Ceres refinement: none, huber or cauchy")->capture_default_str();
  sub->add_option("--loss-scale", a->loss_scale, "loss scale in sigmas of each point")->capture_default_str();
  sub->add_flag("--no-depth-weights", a->no_depth_weights, "weigh all points alike (no Kinect depth-noise model)");
  sub->add_flag("--ltls-only", a->ltls_only, "the paper's method alone (no Ceres refinement)");
  sub->add_option("--outlier-sigmas", a->outlier_sigmas, "reject points beyond this many sigmas (0: off)")
      ->capture_default_str();
  sub->add_option("--accept-rms-m", a->accept_rms_m, "accept the calibration if the residual RMS is below (m)")
      ->capture_default_str();

  setCommand(sub, "calibrate", [a]() {
    if (!a->captures.empty() || !a->joints.empty())
      badOption("--captures", "the capture mode is not implemented yet; give common points with --pairs");
    if (a->pairs.empty()) badOption("--pairs", "is required (CSV of common points)");
    requireFinite("--loss-scale", {a->loss_scale});
    requireFinite("--outlier-sigmas", {a->outlier_sigmas});
    requireFinite("--accept-rms-m", {a->accept_rms_m});
    if (!(a->loss_scale > 0)) badOption("--loss-scale", std::to_string(a->loss_scale) + " (must be > 0)");
    if (a->outlier_sigmas != 0 && !(a->outlier_sigmas >= 1))
      badOption("--outlier-sigmas", std::to_string(a->outlier_sigmas) + " (must be 0 for off, or >= 1)");
    if (!(a->accept_rms_m > 0)) badOption("--accept-rms-m", std::to_string(a->accept_rms_m) + " (must be > 0)");

    calibration::CalibrationSettings s;
    s.ltls.pre_rotation = calibration::preRotationByName(a->pre_rotation, "option --pre-rotation");
    s.refine.loss = calibration::lossByName(a->loss, "option --loss");
    s.refine.loss_scale = a->loss_scale;
    s.refine.depth_weights = !a->no_depth_weights;
    s.refine.outlier_sigmas = a->outlier_sigmas;
    s.refine_with_ceres = !a->ltls_only;
    s.accept_rms_m = a->accept_rms_m;
    s.validate();

    const calibration::PointPairs pairs = calibration::readPairsCsv(a->pairs);
    Stopwatch sw;
    auto rep = calibration::calibrate(pairs, s);
    const double ms = sw.elapsedMs();
    if (!rep) throw CommandError(kExitBadInput, a->pairs + ": " + rep.message());
    if (!a->out.empty())
      writeFileAtomic(a->out, calibration::calibrationYaml(rep.value(), pairs, s, {a->pairs}));

    if (a->json) {
      printJson(summaryJson(rep.value(), pairs, ms, a->out));
    } else {
      const auto& T = rep->T_torso_camera;
      const Vec3 rpy = rpyFromRotation(T.rotationMatrix());
      std::ostringstream o;
      o.precision(6);
      o << "T_torso_camera (" << rep->method_chain.front();
      for (std::size_t i = 1; i < rep->method_chain.size(); ++i) o << " -> " << rep->method_chain[i];
      o << ", " << pairs.size() << " points, " << ms << " ms)\n";
      o << "  scale " << T.scale << "\n  translation_m " << T.translation.transpose() << "\n  rpy_deg "
        << radToDeg(rpy.x()) << " " << radToDeg(rpy.y()) << " " << radToDeg(rpy.z()) << "\n";
      o << "  residual RMS " << 1e3 * rep->residuals.rms_m << " mm, max " << 1e3 * rep->residuals.max_m << " mm ("
        << (rep->accepted ? "accepted" : "NOT accepted") << ", limit " << 1e3 * s.accept_rms_m << " mm)\n";
      o << "  LTLS RMS " << 1e3 * rep->ltls_residuals.rms_m << " mm in " << rep->ltls.iterations
        << " iterations; Umeyama RMS " << 1e3 * rep->umeyama_residuals.rms_m << " mm (all points)\n";
      if (rep->refine)
        for (const auto& r : rep->refine->rejected) o << "  rejected " << r.reason << "\n";
      if (rep->refine && rep->refine->std_dev.available) {
        const auto& d = rep->refine->std_dev;
        o << "  std dev: rotation_deg " << radToDeg(d.rotation_rad.x()) << " " << radToDeg(d.rotation_rad.y()) << " "
          << radToDeg(d.rotation_rad.z()) << ", translation_mm " << 1e3 * d.translation_m.transpose() << ", scale "
          << d.scale << "\n";
      }
      if (!a->out.empty()) o << "  written " << a->out << "\n";
      std::cout << o.str();
    }
    if (!rep->accepted) {
      std::ostringstream m;
      m << a->pairs << ": residual RMS " << 1e3 * rep->residuals.rms_m << " mm exceeds --accept-rms-m "
        << 1e3 * s.accept_rms_m << " mm (calibration not accepted" << (a->out.empty() ? "" : "; written with accepted: false")
        << ")";
      throw CommandError(kExitBadInput, m.str());
    }
    return kExitOk;
  });
}

}  // namespace naograsp::app
