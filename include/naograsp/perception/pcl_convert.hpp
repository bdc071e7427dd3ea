#pragma once
/// \file Named adapter between our Cloud and PCL's point clouds (the only public header that includes PCL).
/// Link naograsp_perception (its pcl_common dependency is public for this header).

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "naograsp/perception/cloud.hpp"

namespace naograsp::perception {

/// Copies `in` into a PCL cloud (width/height and is_dense kept; black when `in` has no colour).
pcl::PointCloud<pcl::PointXYZRGBA> toPcl(const Cloud& in);
/// Copies a PCL cloud into ours (with colour).
Cloud fromPcl(const pcl::PointCloud<pcl::PointXYZRGBA>& in);

}  // namespace naograsp::perception
