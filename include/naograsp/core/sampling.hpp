#pragma once
/// \file Edge sampling counts that cannot overflow. Every checker that tests a motion at a resolution
/// ("a state at least every `resolution` along the edge") computes its sample count here: a count that
/// would not fit, or a resolution that is not a positive finite number, is reported as no count at all, so
/// a caller can refuse the edge (or the setting) instead of silently checking only its ends.

#include <cmath>
#include <cstdint>
#include <optional>

namespace naograsp {

/// Largest number of pieces one edge may be cut into (about 1.7e7 states at 170,000 FCL checks per
/// second would take 100 s: far beyond any sane setting, far below any integer overflow).
inline constexpr std::int64_t kMaxEdgePieces = std::int64_t(1) << 24;

/// The number n >= 1 of equal pieces of an edge of length `span` such that every piece is at most
/// `resolution` long: ceil(span / resolution) (1 for span 0). std::nullopt when span is negative or not
/// finite, when resolution is not a positive finite number, or when n would exceed `max_pieces`.
inline std::optional<std::int64_t> edgePieces(double span, double resolution,
                                              std::int64_t max_pieces = kMaxEdgePieces) {
  if (!(span >= 0.0) || !std::isfinite(span) || !(resolution > 0.0) || !std::isfinite(resolution)) return std::nullopt;
  const double n = std::ceil(span / resolution);  // finite: span finite, resolution > 0 (may be +inf: span huge)
  if (!(n <= static_cast<double>(max_pieces))) return std::nullopt;
  return n < 1.0 ? std::int64_t(1) : static_cast<std::int64_t>(n);
}

}  // namespace naograsp
