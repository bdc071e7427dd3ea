// Strict YAML loading of the perception parameters (one section per stage).
#include <cerrno>
#include <cstdlib>
#include <sstream>
#include <utility>

#include "naograsp/core/validate.hpp"
#include "naograsp/core/yaml_util.hpp"
#include "naograsp/perception/perception_config.hpp"

namespace naograsp::perception {

namespace {
void failAt(const std::string& src, const std::string& key, double v, const std::string& rule) {
  checkField(src, key, false, v, rule);
}
void checkOdd(const std::string& src, const std::string& key, int k) {
  if (k < 1 || k % 2 == 0 || k > 31) failAt(src, key, k, "must be odd, 1..31");
}
}  // namespace

void PerceptionConfig::validate(const std::string& src) const {
  for (int k = 0; k < 3; ++k)
    if (crop.enabled && crop.min_m[k] >= crop.max_m[k]) failAt(src, "crop.min_m", crop.min_m[k], "must be < crop.max_m");
  // Leaves, radii and tolerances: a sane range (1 mm is below the Kinect's depth resolution at any range),
  // which also keeps grid coordinates far from integer overflow.
  if (!(voxel.leaf_size_m >= 0.001 && voxel.leaf_size_m <= 1))
    failAt(src, "voxel.leaf_size_m", voxel.leaf_size_m, "must be in [0.001, 1]");
  if (outliers.window_px < 1 || outliers.window_px > 5) failAt(src, "outliers.window_px", outliers.window_px, "must be 1..5");
  if (outliers.mean_k < 1) failAt(src, "outliers.mean_k", outliers.mean_k, "must be >= 1");
  if (!(outliers.radius_m >= 0.001 && outliers.radius_m <= 1))
    failAt(src, "outliers.radius_m", outliers.radius_m, "must be in [0.001, 1]");
  if (!(outliers.std_mul > 0)) failAt(src, "outliers.std_mul", outliers.std_mul, "must be > 0");
  if (plane.iterations < 1 || plane.iterations > 100000)
    failAt(src, "plane.iterations", plane.iterations, "must be in [1, 100000]");
  if (!(plane.distance_threshold_m > 0)) failAt(src, "plane.distance_threshold_m", plane.distance_threshold_m, "must be > 0");
  if (plane.max_samples < 3) failAt(src, "plane.max_samples", plane.max_samples, "must be >= 3");
  if (!(plane.min_inlier_fraction > 0 && plane.min_inlier_fraction <= 1))
    failAt(src, "plane.min_inlier_fraction", plane.min_inlier_fraction, "must be in (0, 1]");
  if (!(above.min_height_m >= 0 && above.max_height_m > above.min_height_m))
    failAt(src, "above.max_height_m", above.max_height_m, "must be > above.min_height_m >= 0");
  checkHsvRange(src, "color.range", color.range);
  if (color.min_saturation < 0 || color.min_saturation > 255) failAt(src, "color.min_saturation", color.min_saturation, "must be 0..255");
  if (color.min_value < 0 || color.min_value > 255) failAt(src, "color.min_value", color.min_value, "must be 0..255");
  if (color.hue_bin < 1 || color.hue_bin > 90) failAt(src, "color.hue_bin", color.hue_bin, "must be 1..90");
  if (color.sat_bin < 1 || color.sat_bin > 256) failAt(src, "color.sat_bin", color.sat_bin, "must be 1..256");
  if (color.hue_halfwidth < 0 || color.hue_halfwidth > 89) failAt(src, "color.hue_halfwidth", color.hue_halfwidth, "must be 0..89");
  checkOdd(src, "mask.median_ksize", mask.median_ksize);
  checkOdd(src, "mask.open_ksize", mask.open_ksize);
  checkOdd(src, "mask.close_ksize", mask.close_ksize);
  if (!(cluster.tolerance_m >= 0.001 && cluster.tolerance_m <= 1))
    failAt(src, "cluster.tolerance_m", cluster.tolerance_m, "must be in [0.001, 1]");
  if (cluster.window_px < 1 || cluster.window_px > 5) failAt(src, "cluster.window_px", cluster.window_px, "must be 1..5");
  if (cluster.min_points < 1 || cluster.max_points < cluster.min_points)
    failAt(src, "cluster.min_points", cluster.min_points, "need 1 <= min_points <= max_points");
  if (!(target.ambiguity_ratio > 0 && target.ambiguity_ratio <= 1))
    failAt(src, "target.ambiguity_ratio", target.ambiguity_ratio, "must be in (0, 1]");
  if (target.min_points < 1) failAt(src, "target.min_points", target.min_points, "must be >= 1");
  if (!(grow.tolerance_m >= 0.001 && grow.tolerance_m <= 1))
    failAt(src, "grow.tolerance_m", grow.tolerance_m, "must be in [0.001, 1]");
  if (grow.window_px < 1 || grow.window_px > 5) failAt(src, "grow.window_px", grow.window_px, "must be 1..5");
  if (grow.conflict_saturation < 0 || grow.conflict_saturation > 255)
    failAt(src, "grow.conflict_saturation", grow.conflict_saturation, "must be 0..255");
  if (!(grow.min_height_m >= 0 && grow.min_height_m <= above.min_height_m))
    failAt(src, "grow.min_height_m", grow.min_height_m, "must be in [0, above.min_height_m]");
  if (grow.baseline_px < 1 || grow.baseline_px > 20) failAt(src, "grow.baseline_px", grow.baseline_px, "must be 1..20");
  if (!(grow.concave_ratio > 0)) failAt(src, "grow.concave_ratio", grow.concave_ratio, "must be > 0");
  if (!(center.edge_percentile >= 0 && center.edge_percentile < 0.5))
    failAt(src, "center.edge_percentile", center.edge_percentile, "must be in [0, 0.5)");
  if (!(center.grasp_height_fraction >= 0 && center.grasp_height_fraction <= 1))
    failAt(src, "center.grasp_height_fraction", center.grasp_height_fraction, "must be in [0, 1]");
}

PerceptionConfig perceptionConfigFromYaml(const YAML::Node& node, const std::string& src) {
  PerceptionConfig c;
  YamlMap top(node, src);
  unsigned long seed = c.seed;
  top.get("seed", seed);
  c.seed = seed;
  auto hsv = [&](YamlMap& m, const std::string& key, HsvRange& r) {
    std::string s;
    if (m.get(key, s)) r = parseHsvRange(s, src + ": " + m.prefix() + key);
  };
  if (top.has("crop")) {
    YamlMap m = top.map("crop");
    m.get("enabled", c.crop.enabled);
    m.get("min_m", c.crop.min_m);
    m.get("max_m", c.crop.max_m);
    m.finish();
  }
  if (top.has("voxel")) {
    YamlMap m = top.map("voxel");
    m.get("enabled", c.voxel.enabled);
    m.get("leaf_size_m", c.voxel.leaf_size_m);
    m.finish();
  }
  if (top.has("outliers")) {
    YamlMap m = top.map("outliers");
    m.get("enabled", c.outliers.enabled);
    m.get("window_px", c.outliers.window_px);
    m.get("mean_k", c.outliers.mean_k);
    m.get("radius_m", c.outliers.radius_m);
    m.get("std_mul", c.outliers.std_mul);
    m.finish();
  }
  if (top.has("plane")) {
    YamlMap m = top.map("plane");
    m.get("iterations", c.plane.iterations);
    m.get("distance_threshold_m", c.plane.distance_threshold_m);
    m.get("max_samples", c.plane.max_samples);
    m.get("min_inlier_fraction", c.plane.min_inlier_fraction);
    std::string toward;
    if (m.get("normal_toward", toward)) c.plane.normal_toward = parseNormalToward(toward, src + ": plane.normal_toward");
    m.finish();
  }
  if (top.has("above")) {
    YamlMap m = top.map("above");
    m.get("min_height_m", c.above.min_height_m);
    m.get("max_height_m", c.above.max_height_m);
    m.finish();
  }
  if (top.has("color")) {
    YamlMap m = top.map("color");
    std::string mode;
    if (m.get("mode", mode)) c.color.mode = parseColorMode(mode, src + ": color.mode");
    hsv(m, "range", c.color.range);
    m.get("min_saturation", c.color.min_saturation);
    m.get("min_value", c.color.min_value);
    m.get("hue_bin", c.color.hue_bin);
    m.get("sat_bin", c.color.sat_bin);
    m.get("hue_halfwidth", c.color.hue_halfwidth);
    m.finish();
  }
  if (top.has("mask")) {
    YamlMap m = top.map("mask");
    m.get("median_ksize", c.mask.median_ksize);
    m.get("open_ksize", c.mask.open_ksize);
    m.get("close_ksize", c.mask.close_ksize);
    m.finish();
  }
  if (top.has("cluster")) {
    YamlMap m = top.map("cluster");
    m.get("tolerance_m", c.cluster.tolerance_m);
    m.get("window_px", c.cluster.window_px);
    m.get("min_points", c.cluster.min_points);
    m.get("max_points", c.cluster.max_points);
    m.finish();
  }
  if (top.has("target")) {
    YamlMap m = top.map("target");
    if (m.get("hint_m", c.target.hint_m)) c.target.use_hint = true;
    m.get("ambiguity_ratio", c.target.ambiguity_ratio);
    m.get("min_points", c.target.min_points);
    m.finish();
  }
  if (top.has("grow")) {
    YamlMap m = top.map("grow");
    m.get("enabled", c.grow.enabled);
    m.get("tolerance_m", c.grow.tolerance_m);
    m.get("window_px", c.grow.window_px);
    m.get("conflict_saturation", c.grow.conflict_saturation);
    m.get("min_height_m", c.grow.min_height_m);
    m.get("baseline_px", c.grow.baseline_px);
    m.get("concave_ratio", c.grow.concave_ratio);
    m.finish();
  }
  if (top.has("center")) {
    YamlMap m = top.map("center");
    m.get("edge_percentile", c.center.edge_percentile);
    m.get("grasp_height_fraction", c.center.grasp_height_fraction);
    m.finish();
  }
  top.finish();
  c.validate(src);
  return c;
}

PerceptionConfig loadPerceptionConfig(const std::string& path) {
  return perceptionConfigFromYaml(loadYamlFile(path), path);
}

std::string toYaml(const PerceptionConfig& c) {
  std::ostringstream s;
  s.precision(17);
  auto arr = [&](const std::array<double, 3>& a) {
    std::ostringstream t;
    t.precision(17);
    t << '[' << a[0] << ", " << a[1] << ", " << a[2] << ']';
    return t.str();
  };
  auto b = [](bool v) { return v ? "true" : "false"; };
  s << "seed: " << c.seed << "\n";
  s << "crop: {enabled: " << b(c.crop.enabled) << ", min_m: " << arr(c.crop.min_m) << ", max_m: " << arr(c.crop.max_m) << "}\n";
  s << "voxel: {enabled: " << b(c.voxel.enabled) << ", leaf_size_m: " << c.voxel.leaf_size_m << "}\n";
  s << "outliers: {enabled: " << b(c.outliers.enabled) << ", window_px: " << c.outliers.window_px
    << ", mean_k: " << c.outliers.mean_k << ", radius_m: " << c.outliers.radius_m << ", std_mul: " << c.outliers.std_mul << "}\n";
  s << "plane: {iterations: " << c.plane.iterations << ", distance_threshold_m: " << c.plane.distance_threshold_m
    << ", max_samples: " << c.plane.max_samples << ", min_inlier_fraction: " << c.plane.min_inlier_fraction
    << ", normal_toward: " << toString(c.plane.normal_toward) << "}\n";
  s << "above: {min_height_m: " << c.above.min_height_m << ", max_height_m: " << c.above.max_height_m << "}\n";
  s << "color: {mode: " << toString(c.color.mode) << ", range: \"" << c.color.range.toString() << "\", min_saturation: "
    << c.color.min_saturation << ", min_value: " << c.color.min_value << ", hue_bin: " << c.color.hue_bin
    << ", sat_bin: " << c.color.sat_bin << ", hue_halfwidth: " << c.color.hue_halfwidth << "}\n";
  s << "mask: {median_ksize: " << c.mask.median_ksize << ", open_ksize: " << c.mask.open_ksize
    << ", close_ksize: " << c.mask.close_ksize << "}\n";
  s << "cluster: {tolerance_m: " << c.cluster.tolerance_m << ", window_px: " << c.cluster.window_px
    << ", min_points: " << c.cluster.min_points << ", max_points: " << c.cluster.max_points << "}\n";
  s << "target: {";
  if (c.target.use_hint) s << "hint_m: " << arr(c.target.hint_m) << ", ";
  s << "ambiguity_ratio: " << c.target.ambiguity_ratio << ", min_points: " << c.target.min_points << "}\n";
  s << "grow: {enabled: " << b(c.grow.enabled) << ", tolerance_m: " << c.grow.tolerance_m << ", window_px: "
    << c.grow.window_px << ", conflict_saturation: " << c.grow.conflict_saturation << ", min_height_m: "
    << c.grow.min_height_m << ", baseline_px: " << c.grow.baseline_px << ", concave_ratio: " << c.grow.concave_ratio
    << "}\n";
  s << "center: {edge_percentile: " << c.center.edge_percentile << ", grasp_height_fraction: "
    << c.center.grasp_height_fraction << "}\n";
  return s.str();
}

}  // namespace naograsp::perception
