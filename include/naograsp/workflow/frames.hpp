#pragma once
/// \file Camera-frame perception results in the torso frame.

#include "naograsp/calibration/similarity.hpp"
#include "naograsp/mapping/geometry.hpp"
#include "naograsp/perception/pipeline.hpp"

namespace naograsp::workflow {

/// The estimated object box (camera frame) in the torso frame: rotated, moved and scaled by T.
mapping::Box boxToTorso(const perception::OrientedBox& box_camera, const calibration::Similarity& T_torso_camera);

}  // namespace naograsp::workflow
