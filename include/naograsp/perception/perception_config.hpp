#pragma once
/// \file All perception parameters, one section per stage, loaded from one strict YAML file.

#include <cstdint>
#include <string>

#include "naograsp/perception/center.hpp"
#include "naograsp/perception/clusters.hpp"
#include "naograsp/perception/color.hpp"
#include "naograsp/perception/filters.hpp"
#include "naograsp/perception/grow.hpp"
#include "naograsp/perception/plane.hpp"
#include "naograsp/perception/select.hpp"

namespace YAML {
class Node;
}

namespace naograsp::perception {

/// All parameters, loaded from one YAML file (one section per stage) by loadPerceptionConfig.
struct PerceptionConfig {
  CropParams crop;
  VoxelParams voxel;
  OutlierParams outliers;
  PlaneParams plane;
  AboveParams above;
  ColorParams color;
  MaskParams mask;
  ClusterParams cluster;
  TargetParams target;
  GrowParams grow;
  CenterParams center;
  std::uint64_t seed = 1;  ///< RANSAC's random generator.
  /// Throws ConfigError "<source>: <section>.<key> = v (rule)" for the first invalid value.
  void validate(const std::string& source) const;
};
/// Loads and validates a config file (unknown keys rejected). Missing keys keep the defaults.
PerceptionConfig loadPerceptionConfig(const std::string& path);
/// As loadPerceptionConfig, from a parsed node; `source` names it in messages.
PerceptionConfig perceptionConfigFromYaml(const YAML::Node& node, const std::string& source);
/// The config as YAML text (loadable again), for writing next to outputs.
std::string toYaml(const PerceptionConfig& config);

}  // namespace naograsp::perception
