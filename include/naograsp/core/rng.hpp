#pragma once
/// \file The one source of randomness: a seeded generator passed by reference (no global seed).

#include <cstdint>
#include <random>

namespace naograsp {

/// Seeded pseudo-random generator (mt19937_64). Not thread-safe: give each thread its own.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : seed_(seed), engine_(seed) {}
  /// The seed this generator was created with (for logs and output files).
  std::uint64_t seed() const { return seed_; }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(engine_); }
  /// Uniform in [0, 1).
  double uniform01() { return std::uniform_real_distribution<double>(0.0, 1.0)(engine_); }
  /// Normal with the given mean and standard deviation.
  double normal(double mean, double sigma) { return std::normal_distribution<double>(mean, sigma)(engine_); }
  /// Uniform integer in [lo, hi].
  std::int64_t uniformInt(std::int64_t lo, std::int64_t hi) {
    return std::uniform_int_distribution<std::int64_t>(lo, hi)(engine_);
  }
  /// The underlying engine, for std distributions.
  std::mt19937_64& engine() { return engine_; }

 private:
  std::uint64_t seed_;
  std::mt19937_64 engine_;
};

}  // namespace naograsp
