#pragma once
/// \file A grasp run's scene as data for viewers: the map's voxels split into table and obstacles, the
/// target's and the torso's boxes, the arm at a dozen poses and the hand path per segment (written as
/// scene.ply by `naograsp grasp`; the picture scene.png draws the same things).

#include "naograsp/core/ply.hpp"
#include "naograsp/grasp/grasp_config.hpp"
#include "naograsp/workflow/grasp_run.hpp"

namespace naograsp::workflow {

/// The height (torso z, m) at and below which map voxels are the table: the target's base plus one voxel
/// (objects stand on the table); voxels entirely above it are obstacles.
double tableTopZ(const GraspRun& run);

/// scene.ply's content: coloured points and polylines (MeshLab, Open3D, CloudCompare): map voxels (table
/// grey, obstacles brown), the target box's corners and edges (red) and centre, the torso box (blue), the arm
/// at a dozen poses (green: shoulder-elbow-wrist-hand), and the hand path per segment (the picture's colours).
PlyCloud graspScenePly(const grasp::GraspConfig& config, const GraspRun& run);

}  // namespace naograsp::workflow
