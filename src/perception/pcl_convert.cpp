// The named adapter between our Cloud and PCL's point clouds (perception/pcl_convert.hpp).
#include "naograsp/perception/pcl_convert.hpp"

namespace naograsp::perception {

pcl::PointCloud<pcl::PointXYZRGBA> toPcl(const Cloud& in) {
  pcl::PointCloud<pcl::PointXYZRGBA> out;
  out.width = in.width;
  out.height = in.height;
  out.points.resize(in.size());
  bool dense = true;
  for (std::size_t i = 0; i < in.size(); ++i) {
    auto& p = out.points[i];
    p.x = in.xyz[i].x, p.y = in.xyz[i].y, p.z = in.xyz[i].z;
    p.rgba = in.hasColor() ? in.rgba[i] : 0xff000000u;
    dense = dense && in.xyz[i].finite();
  }
  out.is_dense = dense;
  return out;
}

Cloud fromPcl(const pcl::PointCloud<pcl::PointXYZRGBA>& in) {
  Cloud out;
  out.width = in.width;
  out.height = in.height;
  out.xyz.resize(in.size());
  out.rgba.resize(in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    const auto& p = in.points[i];
    out.xyz[i] = Xyz{p.x, p.y, p.z};
    out.rgba[i] = p.rgba;
  }
  return out;
}

}  // namespace naograsp::perception
