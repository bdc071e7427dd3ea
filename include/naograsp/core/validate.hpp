#pragma once
/// \file One way to check a configuration field: `checkField(source, key, ok, value, rule)` throws
/// ConfigError "<source>: <key> = <value> (<rule>)" with the value printed as %g (1e-07, not 0.000000).

#include <string>

namespace naograsp {

/// `v` as printf's %.6g ("1e-07", "0.02", "inf", "nan").
std::string fmtNumber(double v);

/// Throws ConfigError "<source>: <key> = <value> (<rule>)" unless `ok`.
void checkField(const std::string& source, const std::string& key, bool ok, double value, const std::string& rule);

/// True when lo <= v <= hi (false for NaN).
inline bool inRange(double v, double lo, double hi) { return v >= lo && v <= hi; }

}  // namespace naograsp
