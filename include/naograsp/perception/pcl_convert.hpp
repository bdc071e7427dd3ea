#pragma once
/// \file Named adapter between our Cloud and PCL's point clouds (the only public header that includes PCL),
/// both ways, for the point types users hold: PointXYZ, PointXYZRGB, PointXYZRGBA and PointXYZRGBL.
/// Link naograsp::perception (its pcl_common dependency is public for this header).
///
/// What is kept: width and height (organized clouds stay organized), every point in order with its NaNs,
/// the packed colour (PCL's rgba/rgb field, 0xAARRGGBB, bit for bit), the label (PointXYZRGBL), and the
/// sensor viewpoint (PCL's sensor_origin_ and sensor_orientation_, our `viewpoint`). is_dense is computed
/// from the points. PCL's header (frame id, stamp) has no counterpart in Cloud and is not set.
/// \code
///   pcl::PointCloud<pcl::PointXYZRGB> pc = perception::toPcl<pcl::PointXYZRGB>(cloud);
///   perception::Cloud back = perception::fromPcl(pc);
/// \endcode

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "naograsp/perception/cloud.hpp"

namespace naograsp::perception {

/// Copies `in` into `out` (replacing its points). A cloud without colour gives opaque black
/// (0xff000000) in the colour types; one without labels gives label 0 (PointXYZRGBL); PointXYZ drops both.
void toPcl(const Cloud& in, pcl::PointCloud<pcl::PointXYZ>& out);
void toPcl(const Cloud& in, pcl::PointCloud<pcl::PointXYZRGB>& out);
void toPcl(const Cloud& in, pcl::PointCloud<pcl::PointXYZRGBA>& out);
void toPcl(const Cloud& in, pcl::PointCloud<pcl::PointXYZRGBL>& out);

/// `in` as a PCL cloud of `PointT` (one of the four types above; PointXYZRGBA when not named).
template <class PointT = pcl::PointXYZRGBA>
pcl::PointCloud<PointT> toPcl(const Cloud& in) {
  pcl::PointCloud<PointT> out;
  toPcl(in, out);
  return out;
}

/// Copies a PCL cloud into ours: coordinates; colour for the RGB types; colour and labels for PointXYZRGBL.
/// Throws ConfigError when width x height is not the number of points (a cloud PCL itself would mis-index).
Cloud fromPcl(const pcl::PointCloud<pcl::PointXYZ>& in);
Cloud fromPcl(const pcl::PointCloud<pcl::PointXYZRGB>& in);
Cloud fromPcl(const pcl::PointCloud<pcl::PointXYZRGBA>& in);
Cloud fromPcl(const pcl::PointCloud<pcl::PointXYZRGBL>& in);

}  // namespace naograsp::perception
