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

/// `text` with every byte that is not part of valid UTF-8 written as \xNN (the rest unchanged, control
/// characters included): for text that goes into JSON, whose writer refuses invalid UTF-8 (a file name in
/// Latin-1). ASCII text comes back as it is.
std::string validUtf8(const std::string& text);

/// `name` usable as one file or folder name inside an output folder: slashes, backslashes, control
/// characters and bytes that are not UTF-8 become _, a leading dot gets a _ before it (never "", ".", ".."
/// or hidden), at most 120 bytes. For names taken from inputs (a scenario's name, a capture's stem).
std::string safeFileName(const std::string& name);

/// True when lo <= v <= hi (false for NaN).
inline bool inRange(double v, double lo, double hi) { return v >= lo && v <= hi; }

}  // namespace naograsp
