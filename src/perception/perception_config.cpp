// The perception parameters: one field table per stage's parameters drives loading (strict YAML, one section
// per stage), checking and writing (core/config_table.hpp).
#include <string>

#include "naograsp/core/config_table.hpp"
#include "naograsp/core/validate.hpp"
#include "naograsp/core/yaml_util.hpp"
#include "naograsp/perception/perception_config.hpp"

namespace naograsp::perception {

namespace {

using config::atLeast;
using config::closedOpen;
using config::Fields;
using config::greaterThan;
using config::oddIn;
using config::openClosed;

// Leaves, radii and tolerances have a sane range (1 mm is below the Kinect's depth resolution at any range),
// which also keeps grid coordinates far from integer overflow.
const Fields<CropParams>& cropFields() {
  static const auto t = Fields<CropParams>()
                            .field("enabled", &CropParams::enabled)
                            .field("min_m", &CropParams::min_m)
                            .field("max_m", &CropParams::max_m);
  return t;
}
const Fields<VoxelParams>& voxelFields() {
  static const auto t = Fields<VoxelParams>()
                            .field("enabled", &VoxelParams::enabled)
                            .range("leaf_size_m", &VoxelParams::leaf_size_m, 0.001, 1);
  return t;
}
const Fields<OutlierParams>& outlierFields() {
  static const auto t = Fields<OutlierParams>()
                            .field("enabled", &OutlierParams::enabled)
                            .range("window_px", &OutlierParams::window_px, 1, 5)
                            .rule("mean_k", &OutlierParams::mean_k, atLeast(1))
                            .range("radius_m", &OutlierParams::radius_m, 0.001, 1)
                            .rule("std_mul", &OutlierParams::std_mul, greaterThan(0));
  return t;
}
const Fields<PlaneParams>& planeFields() {
  static const auto t = Fields<PlaneParams>()
                            .range("iterations", &PlaneParams::iterations, 1, 100000)
                            .rule("distance_threshold_m", &PlaneParams::distance_threshold_m, greaterThan(0))
                            .rule("max_samples", &PlaneParams::max_samples, atLeast(3))
                            .rule("min_inlier_fraction", &PlaneParams::min_inlier_fraction, openClosed(0, 1))
                            .field("normal_toward", &PlaneParams::normal_toward);
  return t;
}
const Fields<AboveParams>& aboveFields() {
  static const auto t = Fields<AboveParams>()
                            .rule("min_height_m", &AboveParams::min_height_m, atLeast(0))
                            .field("max_height_m", &AboveParams::max_height_m);
  return t;
}
const Fields<ColorParams>& colorFields() {
  static const auto t =
      Fields<ColorParams>()
          .field("mode", &ColorParams::mode)
          .custom(
              "range",
              [](YamlMap& m, const std::string& key, ColorParams& c) {
                std::string s;
                if (m.get(key, s)) c.range = parseHsvRange(s, m.source() + ": " + m.prefix() + key);
              },
              [](const ColorParams& c, std::string& text) {
                text = "\"" + c.range.toString() + "\"";
                return true;
              },
              [](const ColorParams& c, const std::string& source, const std::string& key) {
                checkHsvRange(source, key, c.range);
              })
          .range("min_saturation", &ColorParams::min_saturation, 0, 255)
          .range("min_value", &ColorParams::min_value, 0, 255)
          .range("hue_bin", &ColorParams::hue_bin, 1, 90)
          .range("sat_bin", &ColorParams::sat_bin, 1, 256)
          .range("hue_halfwidth", &ColorParams::hue_halfwidth, 0, 89);
  return t;
}
const Fields<MaskParams>& maskFields() {
  static const auto t = Fields<MaskParams>()
                            .rule("median_ksize", &MaskParams::median_ksize, oddIn(1, 31))
                            .rule("open_ksize", &MaskParams::open_ksize, oddIn(1, 31))
                            .rule("close_ksize", &MaskParams::close_ksize, oddIn(1, 31));
  return t;
}
const Fields<ClusterParams>& clusterFields() {
  static const auto t = Fields<ClusterParams>()
                            .range("tolerance_m", &ClusterParams::tolerance_m, 0.001, 1)
                            .range("window_px", &ClusterParams::window_px, 1, 5)
                            .rule("min_points", &ClusterParams::min_points, atLeast(1))
                            .field("max_points", &ClusterParams::max_points);
  return t;
}
const Fields<TargetParams>& targetFields() {
  static const auto t = Fields<TargetParams>()
                            .custom(  // given, it turns the hint on
                                "hint_m",
                                [](YamlMap& m, const std::string& key, TargetParams& p) {
                                  if (m.get(key, p.hint_m)) p.use_hint = true;
                                },
                                [](const TargetParams& p, std::string& text) {
                                  text = config::yamlText(p.hint_m);
                                  return p.use_hint;
                                })
                            .rule("ambiguity_ratio", &TargetParams::ambiguity_ratio, openClosed(0, 1))
                            .rule("min_points", &TargetParams::min_points, atLeast(1));
  return t;
}
const Fields<GrowParams>& growFields() {
  static const auto t = Fields<GrowParams>()
                            .field("enabled", &GrowParams::enabled)
                            .range("tolerance_m", &GrowParams::tolerance_m, 0.001, 1)
                            .range("window_px", &GrowParams::window_px, 1, 5)
                            .range("conflict_saturation", &GrowParams::conflict_saturation, 0, 255)
                            .rule("min_height_m", &GrowParams::min_height_m, atLeast(0))
                            .range("baseline_px", &GrowParams::baseline_px, 1, 20)
                            .rule("concave_ratio", &GrowParams::concave_ratio, greaterThan(0));
  return t;
}
const Fields<CenterParams>& centerFields() {
  static const auto t = Fields<CenterParams>()
                            .rule("edge_percentile", &CenterParams::edge_percentile, closedOpen(0, 0.5))
                            .range("grasp_height_fraction", &CenterParams::grasp_height_fraction, 0, 1);
  return t;
}

const Fields<PerceptionConfig>& topFields() {
  static const auto t = Fields<PerceptionConfig>().field("seed", &PerceptionConfig::seed);
  return t;
}
const config::Sections<PerceptionConfig>& sections() {
  static const auto t = config::Sections<PerceptionConfig>()
                            .section("crop", &PerceptionConfig::crop, cropFields())
                            .section("voxel", &PerceptionConfig::voxel, voxelFields())
                            .section("outliers", &PerceptionConfig::outliers, outlierFields())
                            .section("plane", &PerceptionConfig::plane, planeFields())
                            .section("above", &PerceptionConfig::above, aboveFields())
                            .section("color", &PerceptionConfig::color, colorFields())
                            .section("mask", &PerceptionConfig::mask, maskFields())
                            .section("cluster", &PerceptionConfig::cluster, clusterFields())
                            .section("target", &PerceptionConfig::target, targetFields())
                            .section("grow", &PerceptionConfig::grow, growFields())
                            .section("center", &PerceptionConfig::center, centerFields());
  return t;
}

}  // namespace

void PerceptionConfig::validate(const std::string& src) const {
  sections().check(*this, src);
  // Rules between fields.
  for (int k = 0; k < 3; ++k)
    checkField(src, "crop.min_m", !crop.enabled || crop.min_m[k] < crop.max_m[k], crop.min_m[k], "must be < crop.max_m");
  checkField(src, "above.max_height_m", above.max_height_m > above.min_height_m, above.max_height_m,
             "must be > above.min_height_m = " + fmtNumber(above.min_height_m));
  checkField(src, "cluster.max_points", cluster.max_points >= cluster.min_points, cluster.max_points,
             "must be >= cluster.min_points = " + std::to_string(cluster.min_points));
  checkField(src, "grow.min_height_m", grow.min_height_m <= above.min_height_m, grow.min_height_m,
             "must be <= above.min_height_m = " + fmtNumber(above.min_height_m));
}

PerceptionConfig perceptionConfigFromYaml(const YAML::Node& node, const std::string& src) {
  PerceptionConfig c;
  YamlMap top(node, src);
  topFields().read(top, c);
  sections().read(top, c);
  top.finish();
  c.validate(src);
  return c;
}

PerceptionConfig loadPerceptionConfig(const std::string& path) {
  return perceptionConfigFromYaml(loadYamlFile(path), path);
}

std::string toYaml(const PerceptionConfig& c) {
  return topFields().flow(c) + "\n" + sections().flowYaml(c);
}

}  // namespace naograsp::perception
