#include "naograsp/core/yaml_util.hpp"

#include <cctype>
#include <cmath>
#include <map>
#include <type_traits>
#include <sstream>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/validate.hpp"

namespace naograsp {

namespace {

// Rejects a mapping anywhere in the document that names one key twice: YAML forbids it, but yaml-cpp keeps
// both and a lookup finds the first, so `arm: left` appended to a file would be silently ignored.
void rejectDuplicateKeys(const YAML::Node& n, const std::string& source, const std::string& path, int depth) {
  if (depth > 64) throw ConfigError(source + ": nested more than 64 levels deep");
  if (n.IsMap()) {
    std::map<std::string, int> seen;  // key -> line
    for (const auto& kv : n) {
      if (kv.first.IsScalar()) {
        const std::string k = kv.first.Scalar();
        const int line = kv.first.Mark().line + 1;
        const auto [it, fresh] = seen.emplace(k, line);
        if (!fresh)
          throw ConfigError(source + ": line " + std::to_string(line) + ": key " + path + k +
                            " appears twice (first on line " + std::to_string(it->second) + ")");
      }
      rejectDuplicateKeys(kv.second, source, path + (kv.first.IsScalar() ? kv.first.Scalar() : "?") + ".", depth + 1);
    }
  } else if (n.IsSequence()) {
    for (std::size_t i = 0; i < n.size(); ++i)
      rejectDuplicateKeys(n[i], source, path.empty() ? "[" + std::to_string(i) + "]." : path.substr(0, path.size() - 1) + "[" + std::to_string(i) + "].", depth + 1);
  }
}

}  // namespace

YAML::Node parseYaml(const std::string& text, const std::string& source) {
  YAML::Node root;
  // A UTF-8 byte order mark (editors on Windows write one) is not part of the first key.
  const bool bom = text.compare(0, 3, "\xEF\xBB\xBF") == 0;
  try {
    root = YAML::Load(bom ? text.substr(3) : text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ": line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  rejectDuplicateKeys(root, source, "", 0);
  return root;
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

// Plain decimal notation only: yaml-cpp would also read 0x10, 0o17 and 0x1p-3 as numbers, which nobody
// writing a robot's configuration means. (.inf and .nan pass here and are refused as not finite.)
bool decimalText(const std::string& t, bool integer) {
  std::size_t i = 0;
  if (i < t.size() && (t[i] == '+' || t[i] == '-')) ++i;
  if (!integer && (t.compare(i, std::string::npos, ".inf") == 0 || t.compare(i, std::string::npos, ".Inf") == 0 ||
                   t.compare(i, std::string::npos, ".INF") == 0))
    return true;
  if (!integer && (t == ".nan" || t == ".NaN" || t == ".NAN")) return true;
  std::size_t digits = 0;
  while (i < t.size() && std::isdigit(static_cast<unsigned char>(t[i]))) ++i, ++digits;
  if (!integer && i < t.size() && t[i] == '.') {
    ++i;
    while (i < t.size() && std::isdigit(static_cast<unsigned char>(t[i]))) ++i, ++digits;
  }
  if (digits == 0) return false;
  if (!integer && i < t.size() && (t[i] == 'e' || t[i] == 'E')) {
    ++i;
    if (i < t.size() && (t[i] == '+' || t[i] == '-')) ++i;
    std::size_t e = 0;
    while (i < t.size() && std::isdigit(static_cast<unsigned char>(t[i]))) ++i, ++e;
    if (e == 0) return false;
  }
  return i == t.size();
}

template <class T>
T scalarAs(const YamlMap& m, const std::string& key, const YAML::Node& n, const char* type) {
  if (!n.IsScalar()) m.fail(key, std::string("must be ") + type);
  if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
    if (!decimalText(n.Scalar(), std::is_integral_v<T>)) {
      bool yaml_number = true;  // 0x10, 0o17, 0x1p-3: numbers to yaml-cpp, not to us
      try {
        (void)n.as<T>();
      } catch (const YAML::Exception&) {
        yaml_number = false;
      }
      m.fail(key, "= '" + printableLine(n.Scalar()) + "' (must be " + type + (yaml_number ? " in decimal notation)" : ")"));
    }
  }
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    m.fail(key, "= '" + printableLine(n.Scalar()) + "' (must be " + type + ")");
  }
}

}  // namespace

double YamlMap::number(const std::string& what, const YAML::Node& n) const {
  const double v = scalarAs<double>(*this, what, n, "a number");
  if (!std::isfinite(v)) fail(what, "= " + printableLine(n.Scalar()) + " (must be finite)");
  return v;
}

bool YamlMap::get(const std::string& key, double& out) {
  if (!has(key)) return false;
  const double v = scalarAs<double>(*this, key, node(key), "a number");
  if (!std::isfinite(v)) fail(key, "= " + printableLine(node_[key].Scalar()) + " (must be finite)");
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
    if (!std::isfinite(x)) fail(k, "= " + printableLine(n[i].Scalar()) + " (must be finite)");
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
