// naograsp eval FILE|DIR [--truth objects.csv] [--config perception.yaml] [--json] [--out DIR]
// Accuracy of the perception pipeline on labelled captures (see perception/eval.hpp). Every frame must be
// evaluated: a bad input (unlabelled cloud, wrong label type, empty folder, not a regular file) stops the
// run with one line and exit 2 before anything is written. With --out: eval.json, eval.csv, eval.png.
#include <cstdio>
#include <filesystem>

#include <optional>

#include "app_common.hpp"
#include "naograsp/core/output_set.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/perception/eval.hpp"
#include "naograsp/perception/pcd_io.hpp"

namespace naograsp::app {
namespace {
namespace fs = std::filesystem;
using namespace naograsp::perception;

void requireRegularFile(const std::string& p, const std::string& what) {
  std::error_code ec;
  const auto st = fs::status(p, ec);
  if (ec || !fs::exists(st)) throw IoError(p + ": " + statProblem(p));
  if (fs::is_directory(st)) throw IoError(p + ": is a folder (" + what + " must be a file)");
  if (!fs::is_regular_file(st)) throw IoError(p + ": not a regular file (FIFO, device or socket; " + what + " must be a file)");
}

std::vector<std::string> gatherFiles(const std::string& in) {
  std::error_code ec;
  const auto st = fs::status(in, ec);
  if (ec || !fs::exists(st)) throw IoError(in + ": " + statProblem(in));
  if (!fs::is_directory(st)) {
    requireRegularFile(in, "a capture");
    return {in};
  }
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(in, ec)) {
    if (e.path().extension() != ".pcd") continue;
    requireRegularFile(e.path().string(), "a capture");  // a FIFO named x.pcd is an error, not skipped
    files.push_back(e.path().string());
  }
  if (ec) throw IoError(in + ": cannot list folder (" + ec.message() + ")");
  if (files.empty()) throw IoError(in + ": empty folder (no .pcd files)");
  // Natural order (learn2 before learn10): by length of the name, then the name.
  std::sort(files.begin(), files.end(), [](const std::string& a, const std::string& b) {
    const auto na = fs::path(a).filename().string(), nb = fs::path(b).filename().string();
    return na.size() != nb.size() ? na.size() < nb.size() : na < nb;
  });
  return files;
}

nlohmann::json scoreJson(const ObjectScore& s) {
  nlohmann::json j = {{"file", s.file}, {"category", s.category}, {"object", s.object}, {"hsv", s.hsv},
                      {"found", s.found}, {"truth_points", s.truth_points}, {"found_points", s.found_points}};
  if (s.found) {
    j["centroid_error_mm"] = s.centroid_error_mm;
    j["center_to_centroid_mm"] = s.center_to_centroid_mm;
    j["iou"] = s.iou >= 0 ? nlohmann::json(s.iou) : nlohmann::json(nullptr);
    j["plane_angle_deg"] = s.plane_angle_deg >= 0 ? nlohmann::json(s.plane_angle_deg) : nlohmann::json(nullptr);
    j["center_model"] = toString(s.center_model);
    j["center_reason"] = s.center_reason;
    j["centroid_camera_m"] = toJson(s.centroid);
    j["center_camera_m"] = toJson(s.center);
    j["selection"] = s.message;
  } else {
    j["error"] = s.message;
  }
  return j;
}

nlohmann::json summaryJson(const EvalSummary& s) {
  return {{"frames", s.frames}, {"objects", s.objects}, {"targets", s.targets}, {"found", s.found},
          {"within_10mm", s.within_10mm}, {"within_20mm", s.within_20mm}, {"median_error_mm", s.median_error_mm},
          {"worst_error_mm", s.worst_error_mm}, {"median_iou", s.median_iou}, {"median_plane_deg", s.median_plane_deg}};
}

struct EvalArgs {
  std::string input, truth, config, out;
  bool json = false;
};
/// Evaluates every frame in order (a signal stops the run: nothing is written, exit 130).
std::vector<FrameEval> evaluateAll(const EvalArgs& o, const std::vector<std::string>& files, const PerceptionConfig& cfg,
                                   const std::map<std::string, std::vector<LabelledObject>>& csv) {
  installStopHandlers();
  std::vector<FrameEval> frames;
  Progress progress("eval", files.size());
  for (std::size_t k = 0; k < files.size(); ++k) {
    if (g_stop_requested)
      throw CommandError(kExitInterrupted, "interrupted at " + files[k] + " (" + std::to_string(files.size() - k) +
                                               " of " + std::to_string(files.size()) + " frames not evaluated); nothing written");
    progress.update(k, fs::path(files[k]).filename().string());
    const Cloud cloud = loadPcd(files[k]);
    FrameTruth truth;
    if (!o.truth.empty()) {
      const auto it = csv.find(fs::path(files[k]).filename().string());
      if (it == csv.end()) throw IoError(files[k] + ": no row in " + o.truth + " for this file");
      truth.objects = it->second;
      if (cloud.hasLabel()) {
        // Labels present too: keep the CSV's centroids, but score IoU against the labels.
        const FrameTruth lab = truthFromLabels(cloud, files[k]);
        truth.object_of_point = lab.object_of_point;
        truth.table_normal = lab.table_normal;
      }
    } else {
      truth = truthFromLabels(cloud, files[k]);
    }
    frames.push_back(evaluateFrame(cloud, files[k], truth, cfg));
  }
  progress.update(files.size());
  progress.finish();

  return frames;
}

/// The report: per frame, per object (also as CSV), per category and overall.
struct EvalReport {
  nlohmann::json j;
  std::string csv;
  std::vector<std::string> categories;
};

EvalReport evalReport(const EvalArgs& o, const std::vector<FrameEval>& frames) {
  EvalReport rep;
  auto& cats = rep.categories;
  auto& j = rep.j;
  auto& csv_out = rep.csv;
  for (const auto& f : frames)
    if (std::find(cats.begin(), cats.end(), f.category) == cats.end()) cats.push_back(f.category);
  j["input"] = o.input;
  j["truth"] = o.truth.empty() ? "labels" : o.truth;
  nlohmann::json objs = nlohmann::json::array(), fr = nlohmann::json::array();
  csv_out = "file,category,object,colour_unique,hsv,found,truth_points,found_points,centroid_error_mm,"
                        "center_to_centroid_mm,iou,plane_angle_deg,center_model,message\n";
  for (const auto& f : frames) {
    fr.push_back({{"file", f.file}, {"category", f.category}, {"objects", f.objects},
                  {"colour_unique", f.unique_objects}, {"pipeline_ms", f.pipeline_ms}});
    for (const auto& t : f.truth) {
      const ObjectScore* s = nullptr;
      for (const auto& x : f.scores)
        if (x.object == t.object) s = &x;
      nlohmann::json row = s ? scoreJson(*s) : nlohmann::json{{"file", f.file}, {"category", f.category},
                                                               {"object", t.object}, {"truth_points", t.points}};
      row["colour_unique"] = t.colour_unique;
      objs.push_back(row);
      char line[512];
      std::string msg = s ? s->message : "not colour-unique: not evaluated";
      std::replace(msg.begin(), msg.end(), ',', ';');
      std::replace(msg.begin(), msg.end(), '\n', ' ');
      std::snprintf(line, sizeof line, "%s,%s,%d,%d,%s,%d,%zu,%zu,%.2f,%.2f,%.4f,%.3f,%s,%s\n", f.file.c_str(),
                    f.category.c_str(), t.object, t.colour_unique ? 1 : 0, s ? s->hsv.c_str() : "", s && s->found ? 1 : 0,
                    t.points, s ? s->found_points : 0, s ? s->centroid_error_mm : -1.0, s ? s->center_to_centroid_mm : -1.0,
                    s ? s->iou : -1.0, s ? s->plane_angle_deg : -1.0, s && s->found ? toString(s->center_model) : "", msg.c_str());
      csv_out += line;
    }
  }
  j["frames"] = fr;
  j["objects"] = objs;
  nlohmann::json by = nlohmann::json::object();
  for (const auto& c : cats) by[c] = summaryJson(summarize(frames, c));
  j["categories"] = by;
  const EvalSummary all = summarize(frames);
  j["summary"] = summaryJson(all);
  return rep;
}

void printEval(const EvalArgs& o, const std::vector<FrameEval>& frames, const EvalReport& rep) {
  const auto& cats = rep.categories;
  const EvalSummary all = summarize(frames);
  {
    std::printf("%-12s %-10s %3s %-16s %7s %8s %6s %6s %-10s\n", "file", "category", "obj", "hsv", "points", "err_mm",
                "iou", "plane", "centre");
    for (const auto& f : frames)
      for (const auto& s : f.scores) {
        if (s.found)
          std::printf("%-12s %-10s %3d %-16s %7zu %8.1f %6.3f %6.2f %-10s\n", s.file.c_str(), s.category.c_str(),
                      s.object, s.hsv.c_str(), s.found_points, s.centroid_error_mm, s.iou, s.plane_angle_deg,
                      toString(s.center_model));
        else
          std::printf("%-12s %-10s %3d %-16s not found: %s\n", s.file.c_str(), s.category.c_str(), s.object,
                      s.hsv.c_str(), s.message.c_str());
      }
    auto line = [](const std::string& name, const EvalSummary& s) {
      std::printf("%-12s %3zu frames %3zu objects %3zu targets: within 10 mm %zu, within 20 mm %zu, median %.1f mm, "
                  "worst %.1f mm, median IoU %.3f, median plane %.2f deg\n", name.c_str(), s.frames, s.objects,
                  s.targets, s.within_10mm, s.within_20mm, s.median_error_mm, s.worst_error_mm, s.median_iou,
                  s.median_plane_deg);
    };
    for (const auto& c : cats) line(c, summarize(frames, c));
    line("all", all);
    if (!o.out.empty()) note("outputs in " + o.out + " (eval.json, eval.csv, eval.png)");
  }
}

int runEval(const EvalArgs& o) {
  const PerceptionConfig cfg = o.config.empty() ? PerceptionConfig{} : loadPerceptionConfig(o.config);
  std::map<std::string, std::vector<LabelledObject>> csv;
  if (!o.truth.empty()) {
    requireRegularFile(o.truth, "--truth");
    csv = loadCentroidCsv(o.truth);
  }
  const std::vector<std::string> files = gatherFiles(o.input);
  {
    // --out is replaced as a whole: it may hold none of the captures, the truth or the config read here.
    std::error_code ec;
    std::vector<NamedPath> inputs = {{fs::is_directory(o.input, ec) ? "capture folder" : "capture", o.input}};
    for (const auto& f : files) inputs.push_back({"capture", f});
    inputs.push_back({"--truth", o.truth});
    inputs.push_back({"--config", o.config});
    requireOutputsSafe(inputs, {}, {{"--out", o.out}});
  }
  std::optional<OutputFolder> folder;
  if (!o.out.empty()) folder.emplace(o.out, "eval");
  const std::vector<FrameEval> frames = evaluateAll(o, files, cfg, csv);
  const EvalReport rep = evalReport(o, frames);
  if (!o.out.empty()) {
    const std::string png = renderEvalPng(frames);
    writeFileAtomic(folder->path("eval.json"), jsonText(rep.j));
    writeFileAtomic(folder->path("eval.csv"), rep.csv);
    writeFileAtomic(folder->path("eval.png"), png);
  }
  if (o.json) printJson(rep.j);
  else printEval(o, frames, rep);
  // Published only after stdout took the results: if it cannot, nothing is written.
  if (folder) {
    requireStdoutWritten();
    folder->commit();
  }
  return 0;
}

}  // namespace

void register_eval(CLI::App& root) {
  auto o = std::make_shared<EvalArgs>();

  CLI::App* sub = root.add_subcommand("eval", "Accuracy of target localisation on labelled captures (label field "
                                              "or a centroid CSV): per object, per category, overall");
  sub->add_option("input", o->input, "A labelled PCD file or a folder of them")->required();
  sub->add_option("--truth", o->truth, "CSV of object centroids (file,object,cx,cy,cz[,hue_band,colour_unique]) "
                                       "instead of the label field");
  sub->add_option("--config", o->config, "Perception parameters (YAML)");
  sub->add_option("--out", o->out, "Write eval.json, eval.csv and eval.png here");
  sub->add_flag("--json", o->json, "Print the evaluation as JSON on stdout");
  describeCommand(sub,
                  {{"naograsp eval ../shared/clouds/mosd_learn --out eval_out",
                    "accuracy on the labelled mOSD captures; eval.json, eval.csv and eval.png in eval_out/"}},
                  {kExitOk, kExitFailure, kExitBadInput, kExitInterrupted});
  setCommand(sub, "eval", [o]() { return runEval(*o); });
}

}  // namespace naograsp::app
