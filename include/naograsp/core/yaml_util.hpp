#pragma once
/// \file Strict YAML mapping onto plain structs (a named adapter: the only core header with yaml-cpp).
/// Every loader follows one pattern: open a YamlMap over the node, read each field (optional ones keep the
/// struct's default), then `finish()`, which rejects any key that was not read. Messages name the source
/// file, the key path and the rule: `grasp.yaml: planner.step_m = -1 (must be > 0)`.

#include <yaml-cpp/yaml.h>

#include <array>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "naograsp/core/error.hpp"

namespace naograsp {

/// Loads a YAML file. Throws IoError if unreadable, ConfigError "file: line L: reason" if malformed.
YAML::Node loadYamlFile(const std::string& path);
/// Parses YAML text; `source` names it in messages.
YAML::Node parseYaml(const std::string& text, const std::string& source);

/// A view of one YAML mapping that records which keys were read.
class YamlMap {
 public:
  /// `source` is the file name, `prefix` the key path of this map ("" at top level, else "planner.").
  /// Throws ConfigError unless `node` is a mapping (an absent/null node is an empty mapping).
  YamlMap(const YAML::Node& node, std::string source, std::string prefix = "");

  bool has(const std::string& key) const;
  /// The raw child node (marks the key as read). Throws if missing.
  YAML::Node node(const std::string& key);
  /// A nested map view; the key path grows by "key.".
  YamlMap map(const std::string& key);

  /// Reads `key` into `out` if present (keeps the default otherwise). Returns whether it was present.
  /// Numbers must be finite. Throws ConfigError on a wrong type.
  bool get(const std::string& key, double& out);
  bool get(const std::string& key, int& out);
  bool get(const std::string& key, unsigned long& out);
  bool get(const std::string& key, bool& out);
  bool get(const std::string& key, std::string& out);
  bool get(const std::string& key, std::vector<double>& out);
  template <std::size_t N>
  bool get(const std::string& key, std::array<double, N>& out) {
    std::vector<double> v;
    if (!get(key, v)) return false;
    if (v.size() != N) fail(key, "has " + std::to_string(v.size()) + " values (expected " + std::to_string(N) + ")");
    for (std::size_t i = 0; i < N; ++i) out[i] = v[i];
    return true;
  }
  /// As get(), but the key must be present.
  template <class T>
  void require(const std::string& key, T& out) {
    if (!get(key, out)) fail(key, "is missing");
  }

  /// A finite number in decimal notation from a node below this map (a list element, a free-form value);
  /// `what` names it in the message ("bounds[1][0]"). Throws ConfigError otherwise.
  double number(const std::string& what, const YAML::Node& n) const;

  /// Throws ConfigError for the first key of the mapping that was never read ("unknown key").
  void finish() const;

  /// Throws ConfigError "<source>: <prefix><key> <what>".
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;
  /// Checks a rule on a value already read, e.g. `check("step_m", step > 0, step, "must be > 0")`.
  void check(const std::string& key, bool ok, double value, const std::string& rule) const;

  const std::string& source() const { return source_; }
  const std::string& prefix() const { return prefix_; }

 private:
  YAML::Node node_;
  std::string source_;
  std::string prefix_;
  std::set<std::string> read_;
};

}  // namespace naograsp
