#pragma once
/// \file Parts of one object seen on both sides of something in front of it.

#include <vector>

#include "naograsp/perception/cloud.hpp"

namespace naograsp::perception {

/// Occlusion: other candidates of the target colour that are parts of the same object seen on both sides of
/// something in front of it. A candidate joins when the image segment between its nearest pixels and the
/// target's crosses only pixels at least 2 cm nearer the sensor (or invalid ones) and the two ends lie at
/// similar range from the sensor (within 3 cm + 15 % of their gap). Organized clouds only (else empty).
/// Returns the indices of the candidates that join.
std::vector<int> occludedParts(const Cloud& cloud, const std::vector<std::vector<int>>& candidates, int target,
                               int min_points);

}  // namespace naograsp::perception
