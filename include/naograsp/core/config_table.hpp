#pragma once
/// \file One field table per config struct drives its reading, writing and checking, after Ceres's
/// `OPTION_GE(num_threads, 1)` lines: each field is written once, with its key and its rule.
///
///   const config::Fields<VoxelParams>& voxelFields() {
///     static const auto t = config::Fields<VoxelParams>()
///                               .field("enabled", &VoxelParams::enabled)
///                               .range("leaf_size_m", &VoxelParams::leaf_size_m, 0.001, 1);
///     return t;
///   }
///
/// read() takes every present key from a YamlMap (the caller's finish() then rejects unknown ones), check()
/// applies the rules (ConfigError "<source>: <prefix><key> = <value> (<rule>)" via checkField), flow() writes
/// "key: value, ..." in table order (numbers with 17 significant digits, so a written config loads back to
/// the same values). Rules that relate two fields stay as code beside the table. For .cpp files only (it
/// includes yaml-cpp through yaml_util.hpp).

#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <optional>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "naograsp/core/enum_names.hpp"
#include "naograsp/core/types.hpp"
#include "naograsp/core/validate.hpp"
#include "naograsp/core/yaml_util.hpp"

namespace naograsp::config {

/// A rule on a number: the test and the words of the message ("must be in [0.001, 1]").
struct Rule {
  std::function<bool(double)> ok;
  std::string text;
};

/// The rule texts, as every config of the project words them.
inline Rule closedRange(double lo, double hi, bool integer) {
  return {[lo, hi](double v) { return v >= lo && v <= hi; },
          integer ? "must be " + fmtNumber(lo) + ".." + fmtNumber(hi)
                  : "must be in [" + fmtNumber(lo) + ", " + fmtNumber(hi) + "]"};
}
/// Finite and above (at least) `lo`: an infinite radius or margin is as wrong as a negative one.
inline Rule greaterThan(double lo) {
  return {[lo](double v) { return std::isfinite(v) && v > lo; }, "must be > " + fmtNumber(lo)};
}
inline Rule atLeast(double lo) {
  return {[lo](double v) { return std::isfinite(v) && v >= lo; }, "must be >= " + fmtNumber(lo)};
}
inline Rule openClosed(double lo, double hi) {
  return {[lo, hi](double v) { return v > lo && v <= hi; }, "must be in (" + fmtNumber(lo) + ", " + fmtNumber(hi) + "]"};
}
inline Rule closedOpen(double lo, double hi) {
  return {[lo, hi](double v) { return v >= lo && v < hi; }, "must be in [" + fmtNumber(lo) + ", " + fmtNumber(hi) + ")"};
}
/// A rule in the caller's words (a range with its reason): "must be in [0.002, 1] m (finer ...)".
inline Rule rule(std::function<bool(double)> ok, std::string text) { return {std::move(ok), std::move(text)}; }
inline Rule oddIn(int lo, int hi) {
  return {[lo, hi](double v) { return v >= lo && v <= hi && static_cast<long long>(v) % 2 == 1; },
          "must be odd, " + std::to_string(lo) + ".." + std::to_string(hi)};
}

/// A number with 17 significant digits (reads back to the same double).
inline std::string yamlNumber(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

/// A value as YAML text: true/false, an enum's name, an integer, a number (yamlNumber), [a, b, c].
template <class T>
std::string yamlText(const T& v) {
  if constexpr (std::is_same_v<T, bool>) {
    return v ? "true" : "false";
  } else if constexpr (std::is_enum_v<T>) {
    return enumName(v);
  } else if constexpr (std::is_integral_v<T>) {
    return std::to_string(v);
  } else if constexpr (std::is_floating_point_v<T>) {
    return yamlNumber(v);
  } else if constexpr (std::is_same_v<T, Vec3>) {
    return "[" + yamlNumber(v.x()) + ", " + yamlNumber(v.y()) + ", " + yamlNumber(v.z()) + "]";
  } else {  // std::array<double, N>
    std::string out = "[";
    for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + yamlNumber(v[i]);
    return out + "]";
  }
}

/// Reads `key` into `out` when present: enums by name (the message names the key), numbers, flags, arrays.
template <class T>
void readField(YamlMap& m, const std::string& key, T& out) {
  if constexpr (std::is_enum_v<T>) {
    std::string text;
    if (m.get(key, text)) out = parseEnum<T>(text, m.source() + ": " + m.prefix() + key);
  } else if constexpr (std::is_same_v<T, Vec3>) {
    std::array<double, 3> a{out.x(), out.y(), out.z()};
    if (m.get(key, a)) out = Vec3(a[0], a[1], a[2]);
  } else if constexpr (std::is_same_v<T, std::uint64_t> && !std::is_same_v<std::uint64_t, unsigned long>) {
    unsigned long v = out;
    if (m.get(key, v)) out = v;
  } else {
    m.get(key, out);
  }
}

/// The field table of struct S.
template <class S>
class Fields {
 public:
  using ReadFn = std::function<void(YamlMap&, const std::string& key, S&)>;
  using WriteFn = std::function<bool(const S&, std::string& text)>;  ///< false: the field is not written
  using CheckFn = std::function<void(const S&, const std::string& source, const std::string& key)>;

  /// A field with no rule beyond its type (bool, int, unsigned, double, enum with a name table, double array,
  /// Vec3; a Vec3 read from YAML is finite, as every number YamlMap reads).
  template <class T>
  Fields& field(const char* key, T S::*m) {
    return addRow(key, m, std::nullopt);
  }
  /// A number in [lo, hi] (integers: "must be lo..hi", else "must be in [lo, hi]").
  template <class T>
  Fields& range(const char* key, T S::*m, double lo, double hi) {
    static_assert(std::is_arithmetic_v<T>, "rules apply to numbers");
    return addRow(key, m, closedRange(lo, hi, std::is_integral_v<T>));
  }
  /// A number under `rule`.
  template <class T>
  Fields& rule(const char* key, T S::*m, Rule r) {
    static_assert(std::is_arithmetic_v<T>, "rules apply to numbers");
    return addRow(key, m, std::move(r));
  }
  /// A field the struct's own functions read, write and check (a parsed text, a value with a presence flag).
  Fields& custom(const char* key, ReadFn read, WriteFn write, CheckFn check = nullptr) {
    rows_.push_back({key, std::move(read), std::move(write), std::move(check)});
    return *this;
  }

  /// Reads every present key into `s` (absent ones keep their values).
  void read(YamlMap& m, S& s) const {
    for (const auto& r : rows_) r.read(m, r.key, s);
  }
  /// Applies each field's rule in table order; keys are named `prefix` + key.
  void check(const S& s, const std::string& source, const std::string& prefix = "") const {
    for (const auto& r : rows_)
      if (r.check) r.check(s, source, prefix + r.key);
  }
  /// "key: value\n" per field, in table order (a block mapping; each line after `indent`).
  std::string block(const S& s, const std::string& indent = "") const {
    std::string out, text;
    for (const auto& r : rows_)
      if (r.write(s, text)) out += indent + r.key + ": " + text + "\n";
    return out;
  }
  /// "key: value, key: value" in table order.
  std::string flow(const S& s) const {
    std::string out, text;
    for (const auto& r : rows_)
      if (r.write(s, text)) out += (out.empty() ? "" : ", ") + r.key + ": " + text;
    return out;
  }

 private:
  struct Row {
    std::string key;
    ReadFn read;
    WriteFn write;
    CheckFn check;
  };

  template <class T>
  Fields& addRow(const char* key, T S::*m, std::optional<Rule> r) {
    CheckFn check;
    if constexpr (std::is_arithmetic_v<T>) {
      if (r)
        check = [m, rule = std::move(*r)](const S& s, const std::string& source, const std::string& k) {
          const double v = static_cast<double>(s.*m);
          checkField(source, k, rule.ok(v), v, rule.text);
        };
    }
    rows_.push_back({key, [m](YamlMap& y, const std::string& k, S& s) { readField(y, k, s.*m); },
                     [m](const S& s, std::string& text) {
                       text = yamlText(s.*m);
                       return true;
                     },
                     std::move(check)});
    return *this;
  }

  std::vector<Row> rows_;
};

/// The sections of a config struct C: each a YAML mapping `name: {...}` over a member struct with its table.
template <class C>
class Sections {
 public:
  template <class S>
  Sections& section(const char* name, S C::*m, const Fields<S>& fields) {
    const Fields<S>* f = &fields;  // tables are function-local statics: they outlive this
    rows_.push_back({name,
                     [m, f](YamlMap& map, C& c) { f->read(map, c.*m); },
                     [m, f](const C& c, const std::string& source, const std::string& prefix) {
                       f->check(c.*m, source, prefix);
                     },
                     [m, f](const C& c) { return f->flow(c.*m); },
                     [m, f](const C& c) { return f->block(c.*m, "  "); }});
    return *this;
  }
  /// Reads each present section (a mapping whose unknown keys are refused).
  void read(YamlMap& top, C& c) const {
    for (const auto& r : rows_)
      if (top.has(r.name)) {
        YamlMap m = top.map(r.name);
        r.read(m, c);
        m.finish();
      }
  }
  /// Checks every section's fields, named "<section>.<key>".
  void check(const C& c, const std::string& source) const {
    for (const auto& r : rows_) r.check(c, source, r.name + ".");
  }
  /// "name:\n  key: value\n..." per section, in order.
  std::string blockYaml(const C& c) const {
    std::string out;
    for (const auto& r : rows_) out += r.name + ":\n" + r.block(c);
    return out;
  }
  /// "name: {key: value, ...}\n" per section, in order.
  std::string flowYaml(const C& c) const {
    std::string out;
    for (const auto& r : rows_) out += r.name + ": {" + r.flow(c) + "}\n";
    return out;
  }

 private:
  struct Row {
    std::string name;
    std::function<void(YamlMap&, C&)> read;
    std::function<void(const C&, const std::string&, const std::string&)> check;
    std::function<std::string(const C&)> flow;
    std::function<std::string(const C&)> block;
  };
  std::vector<Row> rows_;
};

}  // namespace naograsp::config
