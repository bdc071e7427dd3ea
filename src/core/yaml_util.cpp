#include "naograsp/core/yaml_util.hpp"

#include <cmath>
#include <sstream>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/validate.hpp"

namespace naograsp {

YAML::Node parseYaml(const std::string& text, const std::string& source) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ": line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

YAML::Node loadYamlFile(const std::string& path) { return parseYaml(readFile(path), path); }

YamlMap::YamlMap(const YAML::Node& node, std::string source, std::string prefix)
    : node_(node), source_(std::move(source)), prefix_(std::move(prefix)) {
  if (node_ && !node_.IsNull() && !node_.IsMap()) {
    const std::string what = prefix_.empty() ? "top level" : prefix_.substr(0, prefix_.size() - 1);
    throw ConfigError(source_ + ": " + what + " must be a mapping of keys to values");
  }
}

bool YamlMap::has(const std::string& key) const { return node_ && node_.IsMap() && node_[key]; }

void YamlMap::fail(const std::string& key, const std::string& what) const {
  throw ConfigError(source_ + ": " + prefix_ + key + " " + what);
}

void YamlMap::check(const std::string& key, bool ok, double value, const std::string& rule) const {
  if (ok) return;
  fail(key, "= " + fmtNumber(value) + " (" + rule + ")");
}

YAML::Node YamlMap::node(const std::string& key) {
  if (!has(key)) fail(key, "is missing");
  read_.insert(key);
  return node_[key];
}

YamlMap YamlMap::map(const std::string& key) { return YamlMap(node(key), source_, prefix_ + key + "."); }

namespace {

template <class T>
T scalarAs(const YamlMap& m, const std::string& key, const YAML::Node& n, const char* type) {
  if (!n.IsScalar()) m.fail(key, std::string("must be ") + type);
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    m.fail(key, "= '" + n.Scalar() + "' (must be " + type + ")");
  }
}

}  // namespace

bool YamlMap::get(const std::string& key, double& out) {
  if (!has(key)) return false;
  const double v = scalarAs<double>(*this, key, node(key), "a number");
  if (!std::isfinite(v)) fail(key, "= " + node_[key].Scalar() + " (must be finite)");
  out = v;
  return true;
}

bool YamlMap::get(const std::string& key, int& out) {
  if (!has(key)) return false;
  out = scalarAs<int>(*this, key, node(key), "an integer");
  return true;
}

bool YamlMap::get(const std::string& key, unsigned long& out) {
  if (!has(key)) return false;
  const YAML::Node n = node(key);
  if (n.IsScalar() && !n.Scalar().empty() && n.Scalar()[0] == '-') fail(key, "= " + n.Scalar() + " (must be >= 0)");
  out = scalarAs<unsigned long>(*this, key, n, "a non-negative integer");
  return true;
}

bool YamlMap::get(const std::string& key, bool& out) {
  if (!has(key)) return false;
  out = scalarAs<bool>(*this, key, node(key), "true or false");
  return true;
}

bool YamlMap::get(const std::string& key, std::string& out) {
  if (!has(key)) return false;
  out = scalarAs<std::string>(*this, key, node(key), "a string");
  return true;
}

bool YamlMap::get(const std::string& key, std::vector<double>& out) {
  if (!has(key)) return false;
  const YAML::Node n = node(key);
  if (!n.IsSequence()) fail(key, "must be a list of numbers");
  std::vector<double> v;
  for (std::size_t i = 0; i < n.size(); ++i) {
    const std::string k = key + "[" + std::to_string(i) + "]";
    const double x = scalarAs<double>(*this, k, n[i], "a number");
    if (!std::isfinite(x)) fail(k, "= " + n[i].Scalar() + " (must be finite)");
    v.push_back(x);
  }
  out = std::move(v);
  return true;
}

void YamlMap::finish() const {
  if (!node_ || !node_.IsMap()) return;
  for (const auto& kv : node_) {
    // A complex key (`? [a, b] : v`) is valid YAML but never one of ours; it must not escape as a YAML
    // conversion error (found by the scenario fuzzer).
    if (!kv.first.IsScalar())
      throw ConfigError(source_ + ": line " + std::to_string(kv.first.Mark().line + 1) + ": " +
                        (prefix_.empty() ? std::string("a key") : "a key under " + prefix_.substr(0, prefix_.size() - 1)) +
                        " is not a plain name");
    const std::string k = kv.first.Scalar();
    if (!read_.count(k)) fail(k, "is an unknown key");
  }
}

}  // namespace naograsp
