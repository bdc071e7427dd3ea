// The calibration pipeline (LTLS -> Ceres, Umeyama beside), the pairs CSV reader and the calibration file.
#include "naograsp/calibration/calibrate.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/csv.hpp"
#include "naograsp/core/validate.hpp"

namespace naograsp::calibration {

void CalibrationSettings::validate(const std::string& source) const {
  ltls.validate(source);
  refine.validate(source);
  checkField(source, "accept_rms_m", accept_rms_m > 0.0 && accept_rms_m < 1.0, accept_rms_m, "must be in (0, 1) m");
}

Result<CalibrationReport> calibrate(const PointPairs& pairs, const CalibrationSettings& settings) {
  settings.validate();
  if (auto why = findDegeneracy(pairs)) return Result<CalibrationReport>::failure(Status::kInvalidInput, *why);
  CalibrationReport rep;
  Result<LtlsResult> ltls = solveLtls(pairs, settings.ltls);
  if (!ltls) return Result<CalibrationReport>::failure(ltls.status(), ltls.message());
  rep.ltls = ltls.value();
  rep.method_chain.push_back("ltls");
  rep.ltls_residuals = computeResiduals(pairs, rep.ltls.T_torso_camera);
  Result<Similarity> um = solveUmeyama(pairs);
  if (!um) return Result<CalibrationReport>::failure(um.status(), um.message());
  rep.umeyama = um.value();
  rep.umeyama_residuals = computeResiduals(pairs, rep.umeyama);
  rep.T_torso_camera = rep.ltls.T_torso_camera;
  if (settings.refine_with_ceres) {
    RefineSettings rs = settings.refine;
    rs.pre_rotation = settings.ltls.pre_rotation;
    Result<RefineResult> ref = refineCeres(pairs, rep.ltls.T_torso_camera, rs);
    if (!ref) return Result<CalibrationReport>::failure(ref.status(), ref.message());
    rep.refine = ref.value();
    rep.T_torso_camera = rep.refine->T_torso_camera;
    rep.method_chain.push_back("ceres");
    rep.residuals = computeResiduals(pairs, rep.T_torso_camera, &rep.refine->inlier);
  } else {
    rep.residuals = rep.ltls_residuals;
  }
  const double scale = rep.T_torso_camera.scale;
  if (!(rep.residuals.rms_m <= settings.accept_rms_m))
    rep.rejection = "residual RMS " + fmtNumber(1e3 * rep.residuals.rms_m) + " mm exceeds --accept-rms-m " +
                    fmtNumber(1e3 * settings.accept_rms_m) + " mm";
  else if (!(scale >= kMinPlausibleScale && scale <= kMaxPlausibleScale))
    rep.rejection = "fitted scale " + fmtNumber(scale) + " is implausible for a Kinect (must be in [" +
                    fmtNumber(kMinPlausibleScale) + ", " + fmtNumber(kMaxPlausibleScale) + "])";
  rep.accepted = rep.rejection.empty();
  return rep;
}

std::size_t pairsBudget() {
  const char* s = std::getenv("NAOGRASP_MAX_PAIRS");
  if (s && *s) {
    char* end = nullptr;
    errno = 0;
    const unsigned long long v = std::strtoull(s, &end, 10);
    if (errno == 0 && end && *end == '\0' && v > 0) return std::size_t(v);
  }
  return 200000;
}

PointPairs readPairsCsv(const std::string& path) {
  const std::string text = readFile(path);
  // The work is linear but not small (LTLS + Ceres + covariance per pair; calibration_bench measures it): a
  // calibration needs tens of pairs, so a file of many more is refused at once.
  const std::size_t budget = pairsBudget();
  const std::size_t lines = std::size_t(std::count(text.begin(), text.end(), '\n'));
  if (lines > budget + 1000)
    throw ConfigError(path + ": " + std::to_string(lines) + " lines, above the budget of " + std::to_string(budget) +
                      " point pairs (NAOGRASP_MAX_PAIRS allows more)");
  const CsvTable t = parseNumericCsv(text, path, {"kx", "ky", "kz", "rx", "ry", "rz"}, {"weight"});
  if (t.rows.size() > budget)
    throw ConfigError(path + ": " + std::to_string(t.rows.size()) + " point pairs, above the budget of " +
                      std::to_string(budget) + " (NAOGRASP_MAX_PAIRS allows more)");
  PointPairs p;
  p.source = path;
  const int wcol = t.column("weight");
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    for (std::size_t c = 0; c < 6; ++c)
      if (!(std::abs(row[c]) <= kMaxCoordinateM)) {
        std::ostringstream ss;
        ss << path << ":" << t.line_of_row[r] << ":" << c + 1 << " (" << t.header[c] << "): " << fmtNumber(row[c])
           << " m is beyond +-" << fmtNumber(kMaxCoordinateM) << " m (coordinates are metres near the robot)";
        throw ConfigError(ss.str());
      }
    p.camera.emplace_back(row[0], row[1], row[2]);
    p.torso.emplace_back(row[3], row[4], row[5]);
    p.line.push_back(t.line_of_row[r]);
    if (wcol >= 0) {
      const double w = row[static_cast<std::size_t>(wcol)];
      if (!(w > 0.0)) {
        std::ostringstream ss;
        ss << path << ":" << t.line_of_row[r] << ":" << wcol + 1 << ": weight = " << w << " (must be > 0)";
        throw ConfigError(ss.str());
      }
      p.weight.push_back(w);
    }
  }
  if (auto why = findDegeneracy(p)) throw ConfigError(path + ": " + *why);
  return p;
}

namespace {

void emitVec(YAML::Emitter& out, const char* key, const Vec3& v) {
  out << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq << v.x() << v.y() << v.z() << YAML::EndSeq;
}

void emitResiduals(YAML::Emitter& out, const Residuals& r) {
  out << YAML::Key << "rms_m" << YAML::Value << r.rms_m;
  out << YAML::Key << "max_m" << YAML::Value << r.max_m;
}

}  // namespace

std::string calibrationYaml(const CalibrationReport& rep, const PointPairs& pairs, const CalibrationSettings& s,
                            const std::vector<std::string>& inputs, const CaptureSetReport* captures) {
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << "naograsp-calibration/1";
  out << YAML::Key << "frames" << YAML::Value
      << "T_torso_camera maps camera coordinates (m) to NAO torso coordinates: p_torso = scale * R * p_camera + t";
  out << YAML::Key << "T_torso_camera" << YAML::Value << YAML::BeginMap;
  emitSimilarity(out, rep.T_torso_camera);
  out << YAML::EndMap;
  out << YAML::Key << "method_chain" << YAML::Value << YAML::Flow << rep.method_chain;
  out << YAML::Key << "accepted" << YAML::Value << rep.accepted;
  out << YAML::Key << "pre_rotation" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out << s.ltls.pre_rotation(r, c);
  out << YAML::EndSeq;

  out << YAML::Key << "residuals" << YAML::Value << YAML::BeginMap;
  emitResiduals(out, rep.residuals);
  out << YAML::Key << "inliers" << YAML::Value
      << (rep.refine ? pairs.size() - rep.refine->rejected.size() : pairs.size());
  out << YAML::Key << "per_point_m" << YAML::Value << YAML::Flow << rep.residuals.per_point_m;
  out << YAML::EndMap;

  out << YAML::Key << "rejected" << YAML::Value << YAML::BeginSeq;
  if (rep.refine)
    for (const Rejection& r : rep.refine->rejected) {
      out << YAML::BeginMap;
      out << YAML::Key << "index" << YAML::Value << r.index;
      if (r.index < pairs.line.size()) out << YAML::Key << "line" << YAML::Value << pairs.line[r.index];
      out << YAML::Key << "residual_m" << YAML::Value << r.residual_m;
      out << YAML::Key << "threshold_m" << YAML::Value << r.threshold_m;
      out << YAML::Key << "reason" << YAML::Value << r.reason;
      out << YAML::EndMap;
    }
  out << YAML::EndSeq;

  out << YAML::Key << "std_dev" << YAML::Value << YAML::BeginMap;
  if (rep.refine && rep.refine->std_dev.available) {
    const StdDevs& d = rep.refine->std_dev;
    emitVec(out, "rotation_rad", d.rotation_rad);
    emitVec(out, "translation_m", d.translation_m);
    out << YAML::Key << "scale" << YAML::Value << d.scale;
    out << YAML::Key << "sigma0" << YAML::Value << d.sigma0;
  } else {
    out << YAML::Key << "note" << YAML::Value
        << (rep.refine ? rep.refine->std_dev.note : std::string("not computed (LTLS only)"));
  }
  out << YAML::EndMap;

  out << YAML::Key << "ltls" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "T_torso_camera" << YAML::Value << YAML::BeginMap;
  emitSimilarity(out, rep.ltls.T_torso_camera);
  out << YAML::EndMap;
  out << YAML::Key << "iterations" << YAML::Value << rep.ltls.iterations;
  out << YAML::Key << "converged" << YAML::Value << rep.ltls.converged;
  emitResiduals(out, rep.ltls_residuals);
  out << YAML::EndMap;

  out << YAML::Key << "umeyama" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "T_torso_camera" << YAML::Value << YAML::BeginMap;
  emitSimilarity(out, rep.umeyama);
  out << YAML::EndMap;
  emitResiduals(out, rep.umeyama_residuals);
  out << YAML::EndMap;

  out << YAML::Key << "inputs" << YAML::Value << YAML::Flow << inputs;
  if (captures) {
    std::size_t used = 0;
    for (const CaptureRecord& c : captures->captures) used += c.used ? 1 : 0;
    out << YAML::Key << "captures" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "folder" << YAML::Value << captures->folder;
    out << YAML::Key << "joints" << YAML::Value << captures->joints;
    out << YAML::Key << "arm" << YAML::Value << captures->arm;
    emitVec(out, "marker_offset_hand_m", captures->marker_offset_hand_m);
    out << YAML::Key << "marker_radius_m" << YAML::Value << captures->marker_radius_m;
    out << YAML::Key << "marker_hsv" << YAML::Value << captures->marker_hsv;
    out << YAML::Key << "used" << YAML::Value << used;
    out << YAML::Key << "skipped" << YAML::Value << captures->captures.size() - used;
    out << YAML::Key << "list" << YAML::Value << YAML::BeginSeq;
    for (const CaptureRecord& c : captures->captures) {
      out << YAML::BeginMap;
      out << YAML::Key << "file" << YAML::Value << c.file;
      out << YAML::Key << "line" << YAML::Value << c.line;
      out << YAML::Key << "used" << YAML::Value << c.used;
      if (c.used) {
        emitVec(out, "camera_m", c.camera_m);
        emitVec(out, "torso_m", c.torso_m);
        out << YAML::Key << "marker_points" << YAML::Value << c.marker_points;
        out << YAML::Key << "fit_rms_m" << YAML::Value << c.fit_rms_m;
        if (c.pair_index < rep.residuals.per_point_m.size())
          out << YAML::Key << "residual_m" << YAML::Value << rep.residuals.per_point_m[c.pair_index];
        bool rejected = false;
        if (rep.refine)
          for (const Rejection& r : rep.refine->rejected) rejected = rejected || r.index == c.pair_index;
        out << YAML::Key << "rejected" << YAML::Value << rejected;
      } else {
        emitVec(out, "torso_m", c.torso_m);
        out << YAML::Key << "reason" << YAML::Value << c.reason;
      }
      out << YAML::EndMap;
    }
    out << YAML::EndSeq;
    out << YAML::EndMap;
  }
  out << YAML::Key << "settings" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "refine_with_ceres" << YAML::Value << s.refine_with_ceres;
  out << YAML::Key << "loss" << YAML::Value << toString(s.refine.loss);
  out << YAML::Key << "loss_scale" << YAML::Value << s.refine.loss_scale;
  out << YAML::Key << "depth_weights" << YAML::Value << s.refine.depth_weights;
  out << YAML::Key << "outlier_sigmas" << YAML::Value << s.refine.outlier_sigmas;
  out << YAML::Key << "accept_rms_m" << YAML::Value << s.accept_rms_m;
  out << YAML::EndMap;
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

}  // namespace naograsp::calibration
