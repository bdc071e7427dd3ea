// The perception pipeline's driver: the stages of pipeline.hpp composed, timed and their failures named.
#include "naograsp/perception/pipeline.hpp"

#include <algorithm>
#include <optional>
#include <string>
#include <utility>

#include "naograsp/core/timer.hpp"

namespace naograsp::perception {

namespace {

template <class T>
Result<PerceptionResult> stageFail(const std::string& stage, const Result<T>& r) {
  return Result<PerceptionResult>::failure(r.status(), "stage " + stage + ": " + r.message());
}

Result<PerceptionResult> fail(Status s, const std::string& stage, const std::string& why) {
  return Result<PerceptionResult>::failure(s, "stage " + stage + ": " + why);
}

// Times the stages in order into the result.
struct Laps {
  PerceptionResult& res;
  Stopwatch sw;
  void operator()(const char* name) {
    res.timing.push_back({name, sw.elapsedMs()});
    sw.restart();
  }
};

// Stages 7-9 in colour mode: the colour range, the points of that colour (mask filtered when organized), the
// object boundaries the growth will respect, and the colour clusters as the candidates. Empty on success.
std::optional<Result<PerceptionResult>> colourCandidates(const Cloud& cloud, const PerceptionConfig& cfg,
                                                         PerceptionResult& res, std::vector<std::uint8_t>& hsv,
                                                         GrowDomain& domain, Laps& lap) {
  if (!cloud.hasColor())
    return fail(Status::kInvalidInput, "color", "the cloud has no rgb/rgba field (colour segmentation asked; "
                                                "use color.mode: none)");
  hsv = hsvOfPoints(cloud, res.above);
  if (cfg.color.mode == ColorMode::kRange) {
    res.hsv = cfg.color.range;
  } else {
    auto r = chooseHsvRange(cloud, res.above, cfg.color, &hsv);
    if (!r) return stageFail("color", r);
    res.hsv = r.value();
  }
  std::vector<int> sel = segmentColor(cloud, res.above, res.hsv, cloud.organized() ? &res.mask : nullptr, &hsv);
  lap("color");
  if (cloud.organized()) {
    sel = filterMask(cloud, res.mask, res.above, cfg.mask);
    lap("mask_filter");
  }
  if (sel.empty()) return fail(Status::kNotFound, "color", "no above-plane point has a colour in " + res.hsv.toString());
  if (cfg.grow.enabled) {
    // Object boundaries first: colour candidates never span a concave crease (a box of the same hue
    // resting on the target's top, a can on a bowl).
    domain = buildGrowDomain(cloud, res.above, hsv, &res.plane, cfg.grow);
    lap("boundaries");
  }
  res.candidates = euclideanClusters(cloud, sel, cfg.cluster);
  lap("color_clusters");
  return std::nullopt;
}

// Stage 10b in colour mode: the chosen candidate cut at the creases, joined by its parts seen beyond an
// occluder, and grown over its object.
std::vector<int> growChosen(const Cloud& cloud, const PerceptionConfig& cfg, const GrowDomain& domain, int pick,
                            PerceptionResult& res) {
  std::vector<int> chosen = res.candidates[std::size_t(pick)];
  if (domain.hasBoundaries()) {
    // The seed never spans an object boundary: of the chosen colour region cut at the concave creases,
    // the largest piece (a box of a similar hue resting on the target's top stays out).
    std::vector<int> cut;
    for (int i : chosen)
      if (!domain.isCrease(i)) cut.push_back(i);
    std::sort(cut.begin(), cut.end());
    ClusterParams one = cfg.cluster;
    one.min_points = 1;
    const auto pieces = euclideanClusters(cloud, cut, one);
    if (!pieces.empty() && int(pieces[0].size()) >= cfg.target.min_points) chosen = pieces[0];
  }
  if (cloud.organized()) {
    const std::vector<int> parts = occludedParts(cloud, res.candidates, pick, cfg.target.min_points);
    for (int k : parts) chosen.insert(chosen.end(), res.candidates[std::size_t(k)].begin(), res.candidates[std::size_t(k)].end());
    if (!parts.empty())
      res.selection_reason += "; joined " + std::to_string(parts.size()) + " part(s) of the colour seen beyond an occluder";
  }
  const double neighbour = cloud.organized() || !cfg.voxel.enabled ? 0.0 : 1.5 * cfg.voxel.leaf_size_m;
  return growTarget(cloud, chosen, domain, res.hsv, cfg.grow, neighbour);
}

}  // namespace

Result<PerceptionResult> runPipeline(const Cloud& cloud, const PerceptionConfig& cfg) {
  PerceptionResult res;
  Stopwatch total;
  Laps lap{res, Stopwatch()};
  // Stages 1-3: the points in play.
  if (cloud.empty()) return fail(Status::kInvalidInput, "nan_removal", "the cloud has no points");
  std::vector<int> idx = removeNaN(cloud);
  lap("nan_removal");
  if (idx.empty()) return fail(Status::kInvalidInput, "nan_removal", "every point is NaN");
  if (cfg.crop.enabled) idx = cropBox(cloud, idx, cfg.crop);  // (disabled, it would return a copy)
  lap("crop");
  if (idx.empty()) return fail(Status::kNotFound, "crop", "no point inside the crop box");
  if (!cloud.organized()) idx = voxelGrid(cloud, idx, cfg.voxel);
  lap("voxel");
  // Stages 4-6: the table and the objects on it (the band above the plane comes out of the plane's final pass).
  Rng rng(cfg.seed);
  auto plane = fitPlaneAndAbove(cloud, idx, cfg.plane, cfg.above, rng);
  res.filtered = std::move(idx);  // not needed after the plane (moved, not copied: 200k indices)
  lap("plane");
  if (!plane) return stageFail("plane", plane);
  res.plane = std::move(plane.value().plane);
  res.above = removeOutliers(cloud, plane.value().above, cfg.outliers);
  lap("outliers");
  if (res.above.empty()) return fail(Status::kNotFound, "above_plane", "no point above the plane (no objects)");
  res.clusters = euclideanClusters(cloud, res.above, cfg.cluster);
  lap("clusters");
  // Stages 7-9: the candidates.
  res.used_color = cfg.color.mode != ColorMode::kNone;
  std::vector<std::uint8_t> hsv;  // of the above-plane points, computed once for all colour stages
  GrowDomain domain;               // where the target may grow, with the object boundaries
  if (!res.used_color) {
    res.candidates = res.clusters;
  } else if (auto failed = colourCandidates(cloud, cfg, res, hsv, domain, lap)) {
    return std::move(*failed);
  }
  // Stage 10: the target.
  auto pick = selectTarget(cloud, res.candidates, cfg.target);
  if (!pick) return stageFail("target", pick);
  res.selection_reason = describeSelection(cloud, res.candidates, pick.value(), cfg.target);
  std::vector<int> chosen = res.used_color && cfg.grow.enabled ? growChosen(cloud, cfg, domain, pick.value(), res)
                                                               : res.candidates[std::size_t(pick.value())];
  lap("grow");
  // Stage 11: its centre.
  res.target = estimateTarget(cloud, chosen, res.plane, cfg.center);
  lap("center");
  res.total_ms = total.elapsedMs();
  return res;
}

}  // namespace naograsp::perception
