// naograsp cloud FILE_OR_DIR... [--config perception.yaml] [--target-hsv H1:H2,S1:S2,V1:V2] [--hint X,Y,Z]
//                 [--calib calib.yaml] [--out DIR] [--jobs N] [--json]
// Runs the perception pipeline on PCD captures, one file or every *.pcd of a folder, and prints each target's
// centre and the colour range used (the one chosen from the H-S histogram unless --target-hsv gives it).
// Only with --out it writes, for each capture DIR/<stem>/: filtered.pcd, plane_inliers.pcd, cluster_NN.pcd, target.pcd, mask.png,
// annotated.png (a projection for unorganized clouds) and report.json; DIR/perception_config.yaml holds the config used.
// --jobs N processes N captures at once (default: the number of cores); the outputs are byte for byte those
// of --jobs 1 except report.json's timing_ms values (and the summary's ms column), which are measurements.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <optional>
#include <set>
#include <system_error>
#include <thread>

#include "app_common.hpp"
#include "naograsp/core/parallel.hpp"
#include "naograsp/core/output_set.hpp"
#include "naograsp/core/validate.hpp"
#include "naograsp/calibration/similarity.hpp"
#include "naograsp/workflow/scene_checks.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/memory.hpp"
#include "naograsp/core/timer.hpp"
#include "naograsp/core/validate.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/perception/pipeline.hpp"

namespace naograsp::app {
namespace {
namespace fs = std::filesystem;
using namespace naograsp::perception;

nlohmann::json reportJson(const std::string& file, const Cloud& cloud, const PerceptionResult& r, double load_ms) {
  nlohmann::json j;
  j["file"] = file;
  j["status"] = "ok";
  // Coordinates are in the capture's frame (camera optical frame for Kinect captures); with --calib the
  // target is also given in the robot's torso frame (*_torso_m keys, see addTorsoFrame).
  j["frame"] = "camera";
  j["cloud"] = {{"width", cloud.width}, {"height", cloud.height}, {"organized", cloud.organized()},
                {"finite_points", cloud.countFinite()}, {"has_color", cloud.hasColor()}};
  const Vec3& n = r.plane.normal;
  j["plane"] = {{"coefficients", {n.x(), n.y(), n.z(), r.plane.d}}, {"normal", toJson(n)},
                {"inliers", r.plane.inliers.size()}, {"rms_m", r.plane.rms_m}};
  j["color"] = {{"used", r.used_color}, {"hsv", r.used_color ? nlohmann::json(r.hsv.toString()) : nlohmann::json(nullptr)}};
  nlohmann::json cl = nlohmann::json::array();
  for (const auto& c : r.clusters) {
    Vec3 m = Vec3::Zero();
    for (int i : c) m += cloud.xyz[std::size_t(i)].vec();
    cl.push_back({{"points", c.size()}, {"centroid_camera_m", toJson(Vec3(m / double(c.size())))}});
  }
  j["clusters"] = cl;
  const TargetEstimate& t = r.target;
  j["target"] = {{"points", t.indices.size()},
                 {"centroid_camera_m", toJson(t.centroid)},
                 {"center_camera_m", toJson(t.center)},
                 {"grasp_point_camera_m", toJson(t.grasp_point)},
                 {"height_m", t.height_m},
                 {"center_model", toString(t.center_model)},
                 {"center_reason", t.center_reason},
                 {"selection", r.selection_reason},
                 {"bbox", {{"center_m", toJson(t.box.center)}, {"size_m", toJson(t.box.size_m)},
                           {"axes_row_major", toJsonRowMajor(t.box.axes)}}}};
  nlohmann::json tm;
  tm["load"] = load_ms;
  for (const auto& s : r.timing) tm[s.stage] = s.ms;
  tm["pipeline_total"] = r.total_ms;
  j["timing_ms"] = tm;
  return j;
}

/// With a calibration: the target in the torso frame beside its camera-frame keys.
void addTorsoFrame(nlohmann::json& j, const Cloud& cloud, const PerceptionResult& r,
                   const calibration::Similarity& T_torso_camera, const std::string& calib_path) {
  const TargetEstimate& t = r.target;
  j["calibration"] = calib_path;
  // The same plausibility test the grasp run refuses on: the table level, the target in front, above it.
  const auto table = workflow::tableSolid(cloud, r.plane, T_torso_camera);
  const auto problem = workflow::implausibleScene(table, T_torso_camera.apply(t.center), calib_path);
  j["calibration_plausible"] = !problem.has_value();
  if (problem) j["calibration_problem"] = *problem;
  j["target"]["center_torso_m"] = toJson(T_torso_camera.apply(t.center));
  j["target"]["centroid_torso_m"] = toJson(T_torso_camera.apply(t.centroid));
  j["target"]["grasp_point_torso_m"] = toJson(T_torso_camera.apply(t.grasp_point));
  j["plane"]["normal_torso"] = toJson(Vec3(T_torso_camera.applyDirection(r.plane.normal)));
}

/// The picture of a capture: the camera image for organized clouds; for unorganized ones a projection
/// (perspective from the sensor origin when the points lie in front of it, else a view from above),
/// nearest point per pixel. `index` receives the point shown at each pixel (-1: none).
cv::Mat captureImage(const Cloud& cloud, cv::Mat& index) {
  if (cloud.organized()) {
    const int W = int(cloud.width), H = int(cloud.height);
    cv::Mat img(H, W, CV_8UC3, cv::Scalar(0, 0, 0));
    index = cv::Mat(H, W, CV_32SC1);
    for (int i = 0; i < W * H; ++i) {
      const bool ok = cloud.xyz[std::size_t(i)].finite();
      index.at<int>(i / W, i % W) = ok ? i : -1;
      if (!ok) continue;
      const std::uint32_t c = cloud.hasColor() ? cloud.rgba[std::size_t(i)] : 0xFFA0A0A0u;
      img.at<cv::Vec3b>(i / W, i % W) = cv::Vec3b(c & 0xFF, (c >> 8) & 0xFF, (c >> 16) & 0xFF);
    }
    return img;
  }
  const int W = 640, H = 480;
  std::size_t in_front = 0, finite = 0;
  for (const auto& p : cloud.xyz)
    if (p.finite()) {
      ++finite;
      in_front += p.z > 0.05f;
    }
  const bool perspective = finite > 0 && in_front >= 0.9 * double(finite);
  // u, v and depth of a point; the bounds of u, v fitted to the image.
  auto uvd = [&](const Vec3& p) -> Vec3 {
    if (perspective) return Vec3(p.x() / p.z(), p.y() / p.z(), p.z());
    return Vec3(p.x(), -p.y(), -p.z());  // from above: x right, y up the page, nearest = highest
  };
  double u0 = 1e30, u1 = -1e30, v0 = 1e30, v1 = -1e30;
  for (const auto& p : cloud.xyz) {
    if (!p.finite() || (perspective && !(p.z > 0.05f))) continue;
    const Vec3 q = uvd(p.vec());
    u0 = std::min(u0, q.x()), u1 = std::max(u1, q.x()), v0 = std::min(v0, q.y()), v1 = std::max(v1, q.y());
  }
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(0, 0, 0));
  index = cv::Mat(H, W, CV_32SC1, cv::Scalar(-1));
  if (!(u1 > u0) || !(v1 > v0)) return img;
  const double scale = std::min((W - 20) / (u1 - u0), (H - 20) / (v1 - v0));
  cv::Mat depth(H, W, CV_64FC1, cv::Scalar(1e30));
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud.xyz[i];
    if (!p.finite() || (perspective && !(p.z > 0.05f))) continue;
    const Vec3 q = uvd(p.vec());
    const int x = int(10 + (q.x() - u0) * scale), y = int(10 + (q.y() - v0) * scale);
    // A 2x2 splat keeps sparse clouds readable.
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) {
        const int xx = x + dx, yy = y + dy;
        if (xx < 0 || yy < 0 || xx >= W || yy >= H || depth.at<double>(yy, xx) <= q.z()) continue;
        depth.at<double>(yy, xx) = q.z();
        index.at<int>(yy, xx) = int(i);
        const std::uint32_t c = cloud.hasColor() ? cloud.rgba[i] : 0xFFA0A0A0u;
        img.at<cv::Vec3b>(yy, xx) = cv::Vec3b(c & 0xFF, (c >> 8) & 0xFF, (c >> 16) & 0xFF);
      }
  }
  return img;
}

/// annotated.png: the capture with the target outlined (its pixels untouched), the clusters boxed, the pixel
/// nearest the visible centroid marked, and a legend banner with readable text.
cv::Mat annotate(const Cloud& cloud, const PerceptionResult& r) {
  cv::Mat index;
  cv::Mat img = captureImage(cloud, index);
  const int W = img.cols, H = img.rows;
  std::vector<char> is_target(cloud.size(), 0);
  for (int i : r.target.indices) is_target[std::size_t(i)] = 1;
  std::vector<int> cluster_of(cloud.size(), -1);
  for (std::size_t k = 0; k < r.clusters.size(); ++k)
    for (int i : r.clusters[k]) cluster_of[std::size_t(i)] = int(k);
  cv::Mat tmask(H, W, CV_8UC1, cv::Scalar(0));
  std::vector<cv::Rect> boxes(r.clusters.size());
  std::vector<bool> seen(r.clusters.size(), false);
  int best_px = -1;
  double best_d = 1e30;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const int i = index.at<int>(y, x);
      if (i < 0) continue;
      if (is_target[std::size_t(i)]) {
        tmask.at<std::uint8_t>(y, x) = 255;
        const double d = (cloud.xyz[std::size_t(i)].vec() - r.target.centroid).squaredNorm();
        if (d < best_d) best_d = d, best_px = y * W + x;
      }
      const int k = cluster_of[std::size_t(i)];
      if (k < 0) continue;
      const cv::Rect px(x, y, 1, 1);
      boxes[std::size_t(k)] = seen[std::size_t(k)] ? (boxes[std::size_t(k)] | px) : px;
      seen[std::size_t(k)] = true;
    }
  const int thick = std::max(1, W / 320);
  for (std::size_t k = 0; k < boxes.size(); ++k)
    if (seen[k]) cv::rectangle(img, boxes[k], cv::Scalar(0, 220, 255), thick);
  // The target's outline: a dark stroke under a bright one, so it shows on any background.
  cv::Mat closed;
  cv::morphologyEx(tmask, closed, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5}));
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(closed, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  cv::drawContours(img, contours, -1, cv::Scalar(0, 0, 0), thick + 2, cv::LINE_AA);
  cv::drawContours(img, contours, -1, cv::Scalar(0, 255, 0), thick, cv::LINE_AA);
  if (best_px >= 0) {
    const cv::Point c(best_px % W, best_px / W);
    cv::drawMarker(img, c, cv::Scalar(0, 0, 0), cv::MARKER_CROSS, 16, thick + 2);
    cv::drawMarker(img, c, cv::Scalar(255, 0, 255), cv::MARKER_CROSS, 16, thick);
  }
  // Banner: dark background, white text as large as fits the image's width.
  const Vec3& c = r.target.center;
  char line1[160];
  if (r.target.indices.empty()) std::snprintf(line1, sizeof line1, "no target");
  else
    std::snprintf(line1, sizeof line1, "target: %zu points, centre (%.3f, %.3f, %.3f) m (camera frame)",
                  r.target.indices.size(), c.x(), c.y(), c.z());
  const std::vector<std::string> lines = {
      line1, "green outline: the target   magenta cross: nearest the visible centroid",
      "yellow boxes: " + std::to_string(r.clusters.size()) + " clusters" +
          (cloud.organized() ? std::string() : std::string("   (unorganized cloud, projected)"))};
  double fs = 0.6;
  int base = 0;
  for (const auto& l : lines)
    while (fs > 0.3 && cv::getTextSize(l, cv::FONT_HERSHEY_SIMPLEX, fs, 1, &base).width > W - 12) fs -= 0.02;
  const int lh = cv::getTextSize("Ag", cv::FONT_HERSHEY_SIMPLEX, fs, 1, &base).height + base + 6;
  cv::Mat banner(int(lines.size()) * lh + 6, W, CV_8UC3, cv::Scalar(40, 40, 40));
  for (std::size_t k = 0; k < lines.size(); ++k)
    cv::putText(banner, lines[k], {6, int(k + 1) * lh - base}, cv::FONT_HERSHEY_SIMPLEX, fs,
                k == 0 ? cv::Scalar(255, 255, 255) : cv::Scalar(225, 225, 225), 1, cv::LINE_AA);
  cv::Mat out;
  cv::vconcat(banner, img, out);
  return out;
}

/// One capture's outputs, encoded in memory, to be written as one crash-safe set (writeFileSetAtomic: all
/// flushed together, renamed into place, report.json last, one folder sync). `dir` names them in errors.
std::vector<NamedFile> encodeOutputs(const std::string& dir, const Cloud& cloud, const PerceptionResult& r,
                                     const nlohmann::json& report) {
  std::vector<NamedFile> files;
  auto pcd = [&](std::string name, const std::vector<int>& idx) {
    files.push_back({std::move(name), encodePcd(extractIndices(cloud, idx), PcdEncoding::kBinaryCompressed)});
  };
  pcd("filtered.pcd", r.filtered);
  pcd("plane_inliers.pcd", r.plane.inliers);
  for (std::size_t k = 0; k < r.clusters.size(); ++k) {
    char name[48];
    std::snprintf(name, sizeof name, "cluster_%02zu.pcd", k);
    pcd(name, r.clusters[k]);
  }
  pcd("target.pcd", r.target.indices);
  if (cloud.organized() && cloud.hasColor()) {
    const int W = int(cloud.width), H = int(cloud.height);
    cv::Mat mask(H, W, CV_8UC1, cv::Scalar(0));
    if (r.mask.size() == cloud.size()) std::copy(r.mask.begin(), r.mask.end(), mask.data);
    else
      for (int i : r.target.indices) mask.data[i] = 255;
    files.push_back({"mask.png", pngBytes(dir + "/mask.png", mask)});
  }
  if (!cloud.empty()) files.push_back({"annotated.png", pngBytes(dir + "/annotated.png", annotate(cloud, r))});
  files.push_back({"report.json", jsonText(report)});
  return files;
}

struct CloudArgs {
  std::vector<std::string> inputs;
  std::string config, hsv, calib, out;  ///< out: empty writes nothing
  std::vector<double> hint;
  std::string jobs;  ///< --jobs as given; empty: the number of cores
  bool json = false, allow_rejected_calib = false;
  perception::ColorMode color_mode = perception::ColorMode::kAuto;  ///< As configured (for the summary)
};

/// --jobs: captures processed at once, 1..256; empty means the number of cores.
int parseJobs(const std::string& text) {
  if (text.empty()) return int(std::max(1u, std::thread::hardware_concurrency()));
  int v = 0;
  const char* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, v);
  if (r.ec != std::errc() || r.ptr != end || v < 1 || v > 256)
    badOption("--jobs", "'" + printableLine(text, 40) + "' is not a whole number from 1 to 256");
  return v;
}
/// One capture's outcome in a folder run.
struct Row {
  std::string file, status, message;
  std::size_t points = 0;
  Vec3 center = Vec3::Zero();
  double ms = 0;
  std::string hsv;     ///< Colour range used ("none" without colour).
  std::string colour;  ///< The range and how it was chosen (colourSummary).
};


/// The perception parameters from --config, --target-hsv and --hint.
PerceptionConfig configFrom(const CloudArgs& o) {
  PerceptionConfig cfg = o.config.empty() ? PerceptionConfig{} : loadPerceptionConfig(o.config);
  if (!o.hsv.empty()) {
    try {
      cfg.color.range = parseHsvRange(o.hsv, "option --target-hsv");
    } catch (const ConfigError& e) {
      throw CommandError(kExitBadInput, e.what());
    }
    cfg.color.mode = perception::ColorMode::kRange;
  }
  if (!o.hint.empty()) {
    requireFinite("--hint", o.hint);
    cfg.target.use_hint = true;
    cfg.target.hint_m = {o.hint[0], o.hint[1], o.hint[2]};
  }
  return cfg;
}

/// The captures to process: files as given, folders' *.pcd sorted. `folder_mode` when more than one input
/// or a folder was given.
std::vector<std::string> gatherFiles(const CloudArgs& o, bool& folder_mode) {
  // Gather the files: folders contribute their *.pcd, sorted.
  std::vector<std::string> files;
  folder_mode = o.inputs.size() > 1;
  for (const auto& in : o.inputs) {
    std::error_code ec;
    if (fs::is_directory(in, ec)) {
      folder_mode = true;
      std::vector<std::string> here;
      for (const auto& e : fs::directory_iterator(in, ec))
        // Every *.pcd entry: one that is no regular file (a FIFO, a symlink loop) fails as that frame.
        if (e.path().extension() == ".pcd") here.push_back(e.path().string());
      if (ec) throw IoError(in + ": cannot list folder (" + ec.message() + ")");
      std::sort(here.begin(), here.end());
      files.insert(files.end(), here.begin(), here.end());
    } else if (fs::exists(in, ec)) {
      files.push_back(in);
    } else {
      throw IoError(in + ": " + statProblem(in));
    }
  }
  if (files.empty()) throw IoError(o.inputs[0] + ": no .pcd files found");
  return files;
}

struct CloudRun {
  std::vector<Row> rows;
  nlohmann::json reports = nlohmann::json::array();
};

/// One capture's outcome: its row and report, or the exception that ended it (rethrown for a single file);
/// between encoding and writing, its outputs.
struct Outcome {
  Row row;
  nlohmann::json report;
  std::exception_ptr error;
  std::string dir;
  std::vector<NamedFile> outputs;
};

/// Marks `out` failed with the exception being handled.
void fail(Outcome& out) {
  out.error = std::current_exception();
  try {
    throw;
  } catch (const std::exception& e) {
    out.row.message = e.what();
  } catch (...) {
    out.row.message = "unknown error";
  }
  out.row.status = "failed";
  out.report = {{"file", out.row.file}, {"status", "failed"}, {"error", out.row.message}};
  out.outputs.clear();
}

/// Loads and runs capture `file` and encodes its outputs for out/<stem> (written by commitOne); never
/// throws (an error is kept in the outcome).
Outcome prepareOne(const CloudArgs& o, const std::string& file, const std::string& stem, const PerceptionConfig& cfg,
                   const std::optional<calibration::Similarity>& T_torso_camera,
                   const std::optional<calibration::UsableCalibration>& calib) {
  Outcome out;
  Row& row = out.row;
  row.file = file;
  try {
    Stopwatch sw;
    const Cloud cloud = loadPcd(file);
    const double load_ms = sw.elapsedMs();
    auto res = runPipeline(cloud, cfg);
    if (!res) throw CommandError(kExitBadInput, file + ": " + res.message());
    nlohmann::json rep = reportJson(file, cloud, res.value(), load_ms);
    rep["color"]["mode"] = toString(cfg.color.mode);
    for (const auto& st : res->timing) detail(file + ": " + st.stage + " " + fmtNumber(st.ms) + " ms");
    if (T_torso_camera) {
      addTorsoFrame(rep, cloud, res.value(), *T_torso_camera, o.calib);
      rep["calibration_check"] = calibrationJson(*calib);
    }
    if (!o.out.empty()) {  // without --out nothing is encoded or written
      out.dir = o.out + "/" + stem;
      out.outputs = encodeOutputs(out.dir, cloud, res.value(), rep);
    }
    row.status = "ok";
    row.hsv = res->used_color ? res->hsv.toString() : "none";
    row.colour = colourSummary(res.value(), cfg.color.mode);
    row.points = res->target.indices.size();
    row.center = res->target.center;
    row.ms = res->total_ms;
    out.report = std::move(rep);
  } catch (...) {
    fail(out);
  }
  return out;
}

/// Writes a prepared capture's outputs; a write error makes it a failed capture, as any other error.
void commitOne(Outcome& out) {
  if (out.error || out.dir.empty()) return;
  try {
    // Inside the --out folder's staging folder: its commit flushes every file in one batch.
    writeFileSetAtomic(out.dir, out.outputs, FlushToDisk::kLater);
    out.outputs.clear();
  } catch (...) {
    fail(out);
  }
}

/// Processes the captures, `jobs` at a time, each writing its own outputs. Captures are taken in order
/// from one counter, so the ones started always form a prefix of `files`; on a signal no more are started
/// and the running ones are finished. Rows and reports come out in file order whatever the jobs.
CloudRun processFiles(const CloudArgs& o, const std::vector<std::string>& files, bool folder_mode, int jobs,
                      const PerceptionConfig& cfg, const std::optional<calibration::Similarity>& T_torso_camera,
                      const std::optional<calibration::UsableCalibration>& calib) {
  // Output folder names, decided up front in file order (a repeated stem gets _2, _3, ...).
  std::vector<std::string> stems;
  std::set<std::string> used;
  for (const auto& f : files) {
    const std::string base = safeFileName(fs::path(f).stem().string());  // "...pcd" is no path
    std::string stem = base;
    for (int n = 2; used.count(stem); ++n) stem = base + "_" + std::to_string(n);
    used.insert(stem);
    stems.push_back(stem);
  }
  // SIGINT/SIGTERM: the captures being processed are finished, the rest are left out and named on one line.
  installStopHandlers();
  // Freed buffers are reused by the next capture instead of being returned and faulted in afresh (each
  // capture allocates tens of MB: the decompressed cloud, its parts, the encoded outputs).
  keepFreedMemory();
  const std::size_t n = files.size();
  const std::size_t workers = std::min<std::size_t>(std::size_t(std::max(1, jobs)), n);
  // No OpenCV thread pool: its few-millisecond image steps gain nothing from it, and its threads would
  // compete with the frame workers for the same cores (the results do not depend on it).
  setImageThreads(1);
  if (workers > 1) setInnerThreads(1);  // likewise for the library's own parallel loops
  std::vector<Outcome> outcomes(n);
  Progress progress("cloud", n);
  // Workers load, run and encode captures; one writer thread writes the encoded sets (its waits for the disk
  // do not hold up a worker). A capture that failed before writing is done at once.
  const std::size_t started = runBatch(
      n, workers,
      [&](std::size_t k) {
        outcomes[k] = prepareOne(o, files[k], stems[k], cfg, T_torso_camera, calib);
        return !outcomes[k].error;
      },
      [&](std::size_t k) { commitOne(outcomes[k]); }, [] { return bool(g_stop_requested); },
      [&](std::size_t done, std::size_t item) {
        progress.update(done, item < n ? fs::path(files[item]).filename().string() : std::string());
      });
  CloudRun run;
  for (std::size_t k = 0; k < started; ++k) {
    if (outcomes[k].error && !folder_mode) std::rethrow_exception(outcomes[k].error);
    run.rows.push_back(std::move(outcomes[k].row));
    run.reports.push_back(std::move(outcomes[k].report));
  }
  progress.update(run.rows.size());
  progress.finish();
  return run;
}

/// The summary: one line for a file, a table for a folder run (stderr under --json).
void printResults(const CloudArgs& o, const std::vector<std::string>& files, bool folder_mode, const CloudRun& run,
                  std::size_t failed) {
  const auto& rows = run.rows;
  const auto& reports = run.reports;
  if (o.json) {
    printJson(folder_mode ? nlohmann::json{{"files", reports}, {"failed", failed},
                                                {"not_processed", files.size() - rows.size()}} : reports[0]);
  } else if (!folder_mode) {
    const Row& r = rows[0];
    std::printf("%s: target %zu points, centre (%.4f, %.4f, %.4f) m camera frame, colour %s, %.2f ms%s%s\n",
                r.file.c_str(), r.points, r.center.x(), r.center.y(), r.center.z(), r.colour.c_str(), r.ms,
                o.out.empty() ? "" : "; outputs in ", o.out.c_str());
  }
  if (folder_mode) {
    // Summary table (stdout unless --json, where it goes to stderr to keep stdout machine-readable).
    FILE* s = o.json ? stderr : stdout;
    std::fprintf(s, "%-40s %-7s %7s %27s %8s  %s\n", "file", "status", "points", "centre_camera_m", "ms", "hsv");
    for (const auto& r : rows) {
      if (r.status == "ok")
        std::fprintf(s, "%-40s %-7s %7zu %8.4f %8.4f %8.4f %8.2f  %s\n", fs::path(r.file).filename().c_str(), "ok",
                     r.points, r.center.x(), r.center.y(), r.center.z(), r.ms, r.hsv.c_str());
      else
        std::fprintf(s, "%-40s %-7s %s\n", fs::path(r.file).filename().c_str(), "failed", r.message.c_str());
    }
    std::fprintf(s, "%zu files, %zu ok, %zu failed%s; hsv %s%s%s\n", rows.size(), rows.size() - failed, failed,
                 rows.size() < files.size() ? " (interrupted)" : "", colourOrigin(o.color_mode),
                 o.out.empty() ? "" : "; outputs in ", o.out.c_str());
  }
}

int runCloud(const CloudArgs& o) {
  const int jobs = parseJobs(o.jobs);
  std::optional<calibration::Similarity> T_torso_camera;
  std::optional<calibration::UsableCalibration> calib;
  if (!o.calib.empty()) {
    calib = loadCalibOption(o.calib, o.allow_rejected_calib);
    T_torso_camera = calib->T_torso_camera;
  }
  const PerceptionConfig cfg = configFrom(o);
  bool folder_mode = false;
  const std::vector<std::string> files = gatherFiles(o, folder_mode);
  {
    // --out is replaced as a whole: it may hold no capture, capture folder, config or calibration read here.
    std::vector<NamedPath> inputs;
    for (const auto& in : o.inputs) {
      std::error_code ec;
      inputs.push_back({fs::is_directory(in, ec) ? "capture folder" : "capture", in});
    }
    for (const auto& f : files) inputs.push_back({"capture", f});
    inputs.push_back({"--config", o.config});
    inputs.push_back({"--calib", o.calib});
    requireOutputsSafe(inputs, {}, {{"--out", o.out}});
  }
  // The whole --out folder is one output set: the captures' folders are written into its staging folder
  // and published together (no stale cluster_03.pcd of an earlier run, no mix of two runs). Without --out
  // nothing is written.
  std::optional<OutputFolder> folder;
  if (!o.out.empty()) folder.emplace(o.out, "cloud");
  CloudArgs staged = o;
  if (folder) staged.out = folder->staging();
  const CloudRun run = processFiles(staged, files, folder_mode, jobs, cfg, T_torso_camera, calib);
  const auto& rows = run.rows;
  std::size_t failed = 0;
  for (const auto& r : rows) failed += r.status == "ok" ? 0 : 1;
  if (rows.empty()) throw CommandError(kExitInterrupted, "interrupted before " + files[0] + "; nothing written");
  // Committed only once some capture succeeded, so a failing single-file run leaves --out untouched.
  const bool commit = folder && failed < rows.size();
  if (commit) writeFileAtomic(folder->path("perception_config.yaml"), toYaml(cfg));
  if (rows.size() < files.size())
    std::fprintf(stderr, "naograsp cloud: interrupted: %zu of %zu files not processed (first: %s); the outputs of the %zu "
                 "processed are complete\n", files.size() - rows.size(), files.size(), files[rows.size()].c_str(),
                 rows.size());
  CloudArgs shown = o;
  shown.color_mode = cfg.color.mode;
  printResults(shown, files, folder_mode, run, failed);
  // The results are on stdout before the set is published: if stdout cannot take them, nothing is.
  if (commit) {
    requireStdoutWritten();
    folder->commit();
  }
  if (rows.size() < files.size()) return int(kExitInterrupted);
  return failed ? int(kExitBadInput) : 0;
}

}  // namespace

void register_cloud(CLI::App& root) {
  auto o = std::make_shared<CloudArgs>();

  CLI::App* sub = root.add_subcommand("cloud", "Find the table plane and the coloured target's centre in PCD "
                                               "captures (one file or folders of *.pcd)");
  sub->add_option("inputs", o->inputs, "PCD files or folders")->required();
  sub->add_option("--config", o->config, "Perception parameters (YAML; unknown keys rejected)");
  sub->add_option("--target-hsv", o->hsv, "Explicit HSV range H1:H2,S1:S2,V1:V2 (OpenCV units; H1 > H2 wraps, "
                                          "e.g. 170:10 for red); default: chosen from the H-S histogram");
  sub->add_option("--hint", o->hint, "Pick the candidate nearest this point (x y z, cloud frame, m)")->expected(3);
  sub->add_option("--calib", o->calib, "Calibration YAML (T_torso_camera): also report the target in the torso frame");
  addAllowRejectedCalib(sub, o->allow_rejected_calib);
  sub->add_option("--out", o->out, "Write each capture's clouds, mask, annotated image and report.json here (one "
                                  "folder, replaced as a whole); without it nothing is written");
  sub->add_option("--jobs", o->jobs, "Captures processed at once (1 = one after another); outputs are the same "
                                     "whatever the number")
      ->type_name("N")
      ->default_str("number of cores");
  sub->add_flag("--json", o->json, "Print the report(s) as JSON on stdout");
  describeCommand(sub,
                  {{"naograsp cloud clouds/grasp_clear.pcd", "the target's centre in one capture (nothing written)"},
                   {"naograsp cloud clouds/grasp_clear.pcd --calib calib/calib.yaml --json",
                    "the report as JSON, with the target in the torso frame"},
                   {"naograsp cloud clouds --out cloud_out --jobs 2",
                    "every capture of a folder; clouds, masks and reports written to cloud_out/"}},
                  {kExitOk, kExitFailure, kExitBadInput, kExitInterrupted});
  setCommand(sub, "cloud", [o]() { return runCloud(*o); });
}

}  // namespace naograsp::app
