#pragma once
/// \file Target selection among the candidate clusters (colour clusters, or above-plane clusters when the
/// colour mode is "none"): the largest unless a hint point is given, refused when the runner-up is close.

#include <array>
#include <string>
#include <vector>

#include "naograsp/core/error.hpp"
#include "naograsp/perception/cloud.hpp"

namespace naograsp::perception {

/// Target selection parameters.
struct TargetParams {
  bool use_hint = false;                 ///< Nearest cluster to hint_m instead of the largest.
  std::array<double, 3> hint_m{0, 0, 1};  ///< Hint point (cloud frame).
  double ambiguity_ratio = 0.9;          ///< Second-largest >= ratio * largest (no hint): ambiguous.
  int min_points = 30;                   ///< Smallest acceptable target.
};

/// Stage 10: index of the chosen cluster (`clusters` largest first), or kNotFound (none big enough) /
/// kInvalidInput (ambiguous).
Result<int> selectTarget(const Cloud& cloud, const std::vector<std::vector<int>>& clusters, const TargetParams& p);
/// The rule that chose `pick` among `clusters`, in words and figures, for the report.
std::string describeSelection(const Cloud& cloud, const std::vector<std::vector<int>>& clusters, int pick,
                              const TargetParams& p);

}  // namespace naograsp::perception
