#pragma once
/// \file One way to check a configuration field: `checkField(source, key, ok, value, rule)` throws
/// ConfigError "<source>: <key> = <value> (<rule>)" with the value printed as %g (1e-07, not 0.000000).

#include <string>

namespace naograsp {

/// `v` as printf's %.6g ("1e-07", "0.02", "inf", "nan").
std::string fmtNumber(double v);

/// Throws ConfigError "<source>: <key> = <value> (<rule>)" unless `ok`.
void checkField(const std::string& source, const std::string& key, bool ok, double value, const std::string& rule);

/// `text` as one printable line of at most about `max_bytes` bytes: valid UTF-8 is kept, control characters
/// (newlines, NUL, escape) and bytes that are not UTF-8 become \xNN, and a longer text is cut with
/// "... (N more bytes)". For messages that echo input.
std::string printableLine(const std::string& text, std::size_t max_bytes = 400);

/// True when lo <= v <= hi (false for NaN).
inline bool inRange(double v, double lo, double hi) { return v >= lo && v <= hi; }

}  // namespace naograsp
