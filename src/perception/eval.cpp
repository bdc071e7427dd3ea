// Accuracy evaluation on labelled captures: truth from labels or a centroid CSV, the colour-uniqueness rule,
// per-object scores and summaries. See eval.hpp.
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/perception/eval.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "naograsp/core/error.hpp"
#include "naograsp/core/timer.hpp"

namespace naograsp::perception {

namespace {

bool hueIn(int h, int lo, int hi) { return lo <= hi ? (h >= lo && h <= hi) : (h >= lo || h <= hi); }

double medianOf(std::vector<double> v) {
  if (v.empty()) return -1;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];  // the same (upper) median real_eval.py reports
}

}  // namespace

FrameTruth truthFromLabels(const Cloud& cloud, const std::string& source, const UniquenessParams& u) {
  if (!cloud.hasLabel())
    throw IoError(source + ": no label field (unlabelled cloud; give labels or --truth CSV)");
  if (!cloud.hasColor()) throw IoError(source + ": no rgb/rgba field (colour targets need colour)");
  FrameTruth t;
  const std::size_t n = cloud.size();
  t.object_of_point.assign(n, 0);
  std::map<int, std::size_t> slot;
  std::vector<int> finite;
  finite.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!cloud.xyz[i].finite()) continue;
    finite.push_back(int(i));
    const std::uint32_t l = cloud.label[i];
    if (l == 0) continue;
    if (l < 10) {
      t.object_of_point[i] = 1;
      continue;
    }
    if (l > 100000) throw IoError(source + ": label " + std::to_string(l) + " at point " + std::to_string(i) +
                                  " (convention: 0 none, 1-9 table, 10k..10k+9 object k)");
    const int o = int(l / 10);
    t.object_of_point[i] = o;
    auto it = slot.find(o);
    if (it == slot.end()) {
      it = slot.emplace(o, t.objects.size()).first;
      t.objects.push_back(LabelledObject{o, 0, Vec3::Zero(), false, std::nullopt});
    }
    LabelledObject& ob = t.objects[it->second];
    ob.points++;
    ob.centroid += cloud.xyz[i].vec();
  }
  if (t.objects.empty()) throw IoError(source + ": the label field marks no object (labels >= 10)");
  for (auto& o : t.objects) o.centroid /= double(o.points);
  std::sort(t.objects.begin(), t.objects.end(), [](const auto& a, const auto& b) { return a.object < b.object; });
  // Table normal: least squares over the table-labelled points.
  {
    Vec3 m = Vec3::Zero();
    std::size_t c = 0;
    for (int i : finite)
      if (t.object_of_point[std::size_t(i)] == 1) m += cloud.xyz[std::size_t(i)].vec(), ++c;
    if (c >= 100) {
      m /= double(c);
      Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
      for (int i : finite)
        if (t.object_of_point[std::size_t(i)] == 1) {
          const Vec3 q = cloud.xyz[std::size_t(i)].vec() - m;
          S += q * q.transpose();
        }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S);
      Vec3 nn = es.eigenvectors().col(0).normalized();
      if (nn.dot(m) > 0) nn = -nn;  // toward the sensor
      t.table_normal = nn;
    }
  }
  // Colour uniqueness: per object, the hue histogram of its saturated points.
  const std::vector<std::uint8_t> hsv = hsvOfPoints(cloud, finite);
  std::map<int, std::array<std::size_t, 180>> hist;
  std::map<int, std::size_t> sat_count;
  for (const auto& o : t.objects) hist[o.object].fill(0), sat_count[o.object] = 0;
  for (std::size_t k = 0; k < finite.size(); ++k) {
    const int o = t.object_of_point[std::size_t(finite[k])];
    if (o < 2 || hsv[3 * k + 1] < u.min_saturation || hsv[3 * k + 2] < u.min_value) continue;
    hist[o][hsv[3 * k] % 180]++;
    sat_count[o]++;
  }
  for (auto& o : t.objects) {
    const std::size_t ns = sat_count[o.object];
    if (double(ns) < u.min_saturated_fraction * double(o.points) || int(ns) < u.min_saturated_points) continue;
    const auto& h = hist[o.object];
    int best = 0;
    std::size_t best_sum = 0;
    for (int c = 0; c < 180; ++c) {
      std::size_t s = 0;
      for (int d = -u.hue_half; d <= u.hue_half; ++d) s += h[std::size_t((c + d + 180) % 180)];
      if (s > best_sum) best_sum = s, best = c;
    }
    if (double(best_sum) < u.min_band_fraction * double(ns)) continue;
    const int lo = (best - u.hue_half + 180) % 180, hi = (best + u.hue_half) % 180;
    bool clean = true;
    for (const auto& e : t.objects) {
      if (e.object == o.object) continue;
      std::size_t in = 0;
      for (int hh = 0; hh < 180; ++hh)
        if (hueIn(hh, lo, hi)) in += hist[e.object][std::size_t(hh)];
      if (double(in) >= u.max_other_fraction * double(e.points)) clean = false;
    }
    if (!clean) continue;
    o.colour_unique = true;
    o.band = HsvRange{lo, hi, u.min_saturation, 255, u.min_value, 255};
  }
  return t;
}

std::map<std::string, std::vector<LabelledObject>> loadCentroidCsv(const std::string& path) {
  checkInputFile(path);
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open (" + std::strerror(errno) + ")");
  std::string line;
  auto split = [](const std::string& l) {
    std::vector<std::string> out;
    std::string cell;
    std::istringstream ss(l);
    while (std::getline(ss, cell, ',')) {
      while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
      out.push_back(cell);
    }
    if (!l.empty() && l.back() == ',') out.emplace_back();
    return out;
  };
  if (!std::getline(in, line)) throw IoError(path + ": empty (expected a header: file,object,cx,cy,cz)");
  const auto header = split(line);
  auto col = [&](const std::string& n, bool required) {
    for (std::size_t k = 0; k < header.size(); ++k)
      if (header[k] == n) return int(k);
    if (required) throw IoError(path + ": line 1: no column '" + n + "' (need file,object,cx,cy,cz)");
    return -1;
  };
  const int cf = col("file", true), co = col("object", true), cx = col("cx", true), cy = col("cy", true),
            cz = col("cz", true), cb = col("hue_band", false), cu = col("colour_unique", false);
  std::map<std::string, std::vector<LabelledObject>> out;
  int lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line == "\r") continue;
    const auto cells = split(line);
    const std::string where = path + ": line " + std::to_string(lineno);
    if (cells.size() < header.size())
      throw IoError(where + ": " + std::to_string(cells.size()) + " cells (expected " + std::to_string(header.size()) + ")");
    auto num = [&](int c) {
      char* end = nullptr;
      const double v = std::strtod(cells[std::size_t(c)].c_str(), &end);
      if (cells[std::size_t(c)].empty() || *end != '\0' || !std::isfinite(v))
        throw IoError(where + ": column " + header[std::size_t(c)] + " = '" + cells[std::size_t(c)] + "' (not a number)");
      return v;
    };
    LabelledObject o;
    o.object = int(num(co));
    o.centroid = Vec3(num(cx), num(cy), num(cz));
    if (cu >= 0 && cb >= 0 && cells[std::size_t(cu)] == "1") {
      const std::string band = cells[std::size_t(cb)];
      try {
        const HsvRange h = parseHsvRange(band + ",100:255,40:255", where + ": hue_band");
        o.colour_unique = true;
        o.band = h;
      } catch (const ConfigError& e) {
        throw IoError(e.what());
      }
    }
    out[std::filesystem::path(cells[std::size_t(cf)]).filename().string()].push_back(o);
  }
  return out;
}

std::string sceneCategory(const std::string& file_name) {
  static const std::regex re(R"((learn|test)(\d+)\.pcd)");
  std::smatch m;
  if (!std::regex_match(file_name, m, re)) return "uncategorised";
  const int k = std::stoi(m[2].str());
  if (m[1] == "learn") {
    if (k <= 16) return "boxes";
    if (k <= 24) return "stacked";
    if (k <= 32) return "occluded";
    if (k <= 44) return "cylindric";
    return "uncategorised";
  }
  // mOSD test set (README): boxes 0-15, stacked 16-23, occluded 24-30, cylindric 31-44, mixed 45-50,
  // complex 51-65.
  if (k <= 15) return "boxes";
  if (k <= 23) return "stacked";
  if (k <= 30) return "occluded";
  if (k <= 44) return "cylindric";
  if (k <= 50) return "mixed";
  return "complex";
}

FrameEval evaluateFrame(const Cloud& cloud, const std::string& path, const FrameTruth& truth,
                        const PerceptionConfig& base) {
  FrameEval f;
  f.path = path;
  f.file = std::filesystem::path(path).filename().string();
  f.category = sceneCategory(f.file);
  f.width = cloud.width, f.height = cloud.height;
  f.truth = truth.objects;
  f.object_of_point = truth.object_of_point;
  if (cloud.organized()) f.rgba = cloud.rgba;
  f.objects = truth.objects.size();
  for (const auto& o : truth.objects) {
    if (!o.colour_unique || !o.band) continue;
    ++f.unique_objects;
    ObjectScore s;
    s.file = f.file, s.category = f.category, s.object = o.object;
    s.truth_points = o.points;
    PerceptionConfig cfg = base;
    cfg.color.mode = perception::ColorMode::kRange;
    cfg.color.range = *o.band;
    s.hsv = o.band->toString();
    Stopwatch sw;
    const auto r = runPipeline(cloud, cfg);
    f.pipeline_ms += sw.elapsedMs();
    if (!r) {
      s.message = r.message();
      f.scores.push_back(std::move(s));
      continue;
    }
    s.found = true;
    s.message = r->selection_reason;
    const TargetEstimate& t = r->target;
    s.found_points = t.indices.size();
    s.centroid = t.centroid, s.center = t.center;
    s.centroid_error_mm = 1000.0 * (t.centroid - o.centroid).norm();
    s.center_to_centroid_mm = 1000.0 * (t.center - o.centroid).norm();
    s.center_model = t.center_model;
    s.center_reason = t.center_reason;
    s.found_indices = t.indices;
    if (!truth.object_of_point.empty()) {
      // Unorganized clouds are voxelised first: the truth is then the labelled points the pipeline kept.
      std::size_t labelled = o.points;
      if (!cloud.organized()) {
        labelled = 0;
        for (int i : r->filtered) labelled += truth.object_of_point[std::size_t(i)] == o.object ? 1 : 0;
      }
      std::size_t inter = 0;
      for (int i : t.indices) inter += truth.object_of_point[std::size_t(i)] == o.object ? 1 : 0;
      s.iou = double(inter) / double(std::max<std::size_t>(1, labelled + t.indices.size() - inter));
    }
    if (truth.table_normal) {
      const double c = std::clamp(std::abs(r->plane.normal.dot(*truth.table_normal)), 0.0, 1.0);
      s.plane_angle_deg = std::acos(c) * 180.0 / 3.14159265358979323846;
    }
    f.scores.push_back(std::move(s));
  }
  return f;
}

EvalSummary summarize(const std::vector<FrameEval>& frames, const std::string& category) {
  EvalSummary s;
  std::vector<double> err, iou, ang;
  for (const auto& f : frames) {
    if (!category.empty() && f.category != category) continue;
    ++s.frames;
    s.objects += f.objects;
    for (const auto& o : f.scores) {
      ++s.targets;
      // A target not found counts as an infinite error (it is a failure, not a missing row).
      const double e = o.found ? o.centroid_error_mm : 1e9;
      err.push_back(e);
      if (o.found) ++s.found;
      if (e <= 10) ++s.within_10mm;
      if (e <= 20) ++s.within_20mm;
      if (o.iou >= 0 || !o.found) iou.push_back(o.found ? o.iou : 0.0);
      if (o.plane_angle_deg >= 0) ang.push_back(o.plane_angle_deg);
      s.worst_error_mm = std::max(s.worst_error_mm, e);
    }
  }
  s.median_error_mm = medianOf(err);
  s.median_iou = medianOf(iou);
  s.median_plane_deg = medianOf(ang);
  return s;
}

}  // namespace naograsp::perception
