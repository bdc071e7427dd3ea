// The named adapter between our Cloud and PCL's point clouds (perception/pcl_convert.hpp).
#include "naograsp/perception/pcl_convert.hpp"

#include <algorithm>
#include <cstdint>
#include <string>
#include <type_traits>

#include "naograsp/core/error.hpp"

namespace naograsp::perception {
namespace {

template <class PointT>
constexpr bool kHasColor = !std::is_same_v<PointT, pcl::PointXYZ>;
template <class PointT>
constexpr bool kHasLabel = std::is_same_v<PointT, pcl::PointXYZRGBL>;

/// Refuses a shape whose width x height is not its number of points (either side of the conversion).
void checkShape(const char* what, std::uint64_t width, std::uint64_t height, std::uint64_t points) {
  if (width * height != points)
    throw ConfigError(std::string(what) + ": width x height = " + std::to_string(width) + " x " +
                      std::to_string(height) + " but it holds " + std::to_string(points) + " points");
}

template <class PointT>
void toPclImpl(const Cloud& in, pcl::PointCloud<PointT>& out) {
  checkShape("Cloud", in.width, in.height, in.size());
  if ((in.hasColor() && in.rgba.size() != in.size()) || (in.hasLabel() && in.label.size() != in.size()))
    throw ConfigError("Cloud: " + std::to_string(in.size()) + " points but " + std::to_string(in.rgba.size()) +
                      " colours and " + std::to_string(in.label.size()) + " labels");
  out.points.resize(in.size());
  out.width = in.width;
  out.height = in.height;
  bool dense = true;
  for (std::size_t i = 0; i < in.size(); ++i) {
    PointT& p = out.points[i];
    p.x = in.xyz[i].x, p.y = in.xyz[i].y, p.z = in.xyz[i].z;
    if constexpr (kHasColor<PointT>) p.rgba = in.hasColor() ? in.rgba[i] : 0xff000000u;
    if constexpr (kHasLabel<PointT>) p.label = in.hasLabel() ? in.label[i] : 0u;
    dense = dense && in.xyz[i].finite();
  }
  out.is_dense = dense;
  const double* v = in.viewpoint;  // tx ty tz qw qx qy qz
  out.sensor_origin_ = Eigen::Vector4f(float(v[0]), float(v[1]), float(v[2]), 0.0f);
  out.sensor_orientation_ = Eigen::Quaternionf(float(v[3]), float(v[4]), float(v[5]), float(v[6]));
}

template <class PointT>
Cloud fromPclImpl(const pcl::PointCloud<PointT>& in) {
  checkShape("PCL cloud", in.width, in.height, in.size());
  Cloud out;
  out.width = in.width;
  out.height = in.height;
  out.xyz.resize(in.size());
  if constexpr (kHasColor<PointT>) out.rgba.resize(in.size());
  if constexpr (kHasLabel<PointT>) out.label.resize(in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    const PointT& p = in.points[i];
    out.xyz[i] = Xyz{p.x, p.y, p.z};
    if constexpr (kHasColor<PointT>) out.rgba[i] = p.rgba;
    if constexpr (kHasLabel<PointT>) out.label[i] = p.label;
  }
  const Eigen::Vector4f& o = in.sensor_origin_;
  const Eigen::Quaternionf& q = in.sensor_orientation_;
  const double v[7] = {o.x(), o.y(), o.z(), q.w(), q.x(), q.y(), q.z()};
  std::copy(v, v + 7, out.viewpoint);
  return out;
}

}  // namespace

void toPcl(const Cloud& in, pcl::PointCloud<pcl::PointXYZ>& out) { toPclImpl(in, out); }
void toPcl(const Cloud& in, pcl::PointCloud<pcl::PointXYZRGB>& out) { toPclImpl(in, out); }
void toPcl(const Cloud& in, pcl::PointCloud<pcl::PointXYZRGBA>& out) { toPclImpl(in, out); }
void toPcl(const Cloud& in, pcl::PointCloud<pcl::PointXYZRGBL>& out) { toPclImpl(in, out); }

Cloud fromPcl(const pcl::PointCloud<pcl::PointXYZ>& in) { return fromPclImpl(in); }
Cloud fromPcl(const pcl::PointCloud<pcl::PointXYZRGB>& in) { return fromPclImpl(in); }
Cloud fromPcl(const pcl::PointCloud<pcl::PointXYZRGBA>& in) { return fromPclImpl(in); }
Cloud fromPcl(const pcl::PointCloud<pcl::PointXYZRGBL>& in) { return fromPclImpl(in); }

}  // namespace naograsp::perception
