// PCL as the reference: its PCD loader and the stock tutorial pipeline
// (https://pcl.readthedocs.io/projects/tutorials/en/latest/cluster_extraction.html).
#include "naograsp/peers/pcl_reference.hpp"

#include <pcl/ModelCoefficients.h>
#include <pcl/filters/extract_indices.h>
#include <pcl/filters/filter.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <algorithm>

#include "naograsp/core/error.hpp"
#include "naograsp/core/timer.hpp"
#include "naograsp/perception/pcl_convert.hpp"

namespace naograsp::peers {

using namespace naograsp::perception;

Cloud loadPcdWithPcl(const std::string& path, bool with_label) {
  if (with_label) {
    pcl::PointCloud<pcl::PointXYZRGBL> c;
    if (pcl::io::loadPCDFile(path, c) != 0) throw IoError(path + ": PCL cannot load it");
    Cloud out;
    out.width = c.width;
    out.height = c.height;
    for (const auto& p : c.points) {
      out.xyz.push_back(Xyz{p.x, p.y, p.z});
      out.rgba.push_back(p.rgba);
      out.label.push_back(p.label);
    }
    return out;
  }
  pcl::PointCloud<pcl::PointXYZRGBA> c;
  if (pcl::io::loadPCDFile(path, c) != 0) throw IoError(path + ": PCL cannot load it");
  return fromPcl(c);
}

struct PclCloud::Impl {
  pcl::PointCloud<pcl::PointXYZRGBA>::Ptr cloud;
};

PclCloud::PclCloud(const Cloud& in) {
  auto m = std::make_shared<Impl>();
  m->cloud.reset(new pcl::PointCloud<pcl::PointXYZRGBA>(toPcl(in)));
  impl = m;
}

PclCloud PclCloud::load(const std::string& path) {
  auto m = std::make_shared<Impl>();
  m->cloud.reset(new pcl::PointCloud<pcl::PointXYZRGBA>);
  if (pcl::io::loadPCDFile(path, *m->cloud) != 0) throw IoError(path + ": PCL cannot load it");
  PclCloud c;
  c.impl = m;
  return c;
}

std::size_t PclCloud::size() const { return impl->cloud->size(); }
bool PclCloud::isDense() const { return impl->cloud->is_dense; }

PclTutorialResult runPclTutorialPipeline(const Cloud& in, const PclTutorialParams& prm) {
  return runPclTutorialPipeline(PclCloud(in), prm);
}

PclTutorialResult runPclTutorialPipeline(const PclCloud& in, const PclTutorialParams& prm) {
  using PointT = pcl::PointXYZRGBA;
  PclTutorialResult r;
  const pcl::PointCloud<PointT>::ConstPtr cloud = in.impl->cloud;
  Stopwatch sw;
  pcl::PointCloud<PointT>::Ptr finite(new pcl::PointCloud<PointT>);
  pcl::Indices idx;
  pcl::removeNaNFromPointCloud(*cloud, *finite, idx);
  r.ms_remove_nan = sw.elapsedMs();

  sw.restart();
  pcl::PointCloud<PointT>::Ptr filtered(new pcl::PointCloud<PointT>);
  if (prm.leaf_size_m > 0) {
    pcl::VoxelGrid<PointT> vg;
    vg.setInputCloud(finite);
    vg.setLeafSize(prm.leaf_size_m, prm.leaf_size_m, prm.leaf_size_m);
    vg.filter(*filtered);
  } else {
    filtered = finite;
  }
  r.ms_voxel = sw.elapsedMs();
  r.filtered_points = filtered->size();

  sw.restart();
  pcl::SACSegmentation<PointT> seg;
  pcl::PointIndices::Ptr inliers(new pcl::PointIndices);
  pcl::ModelCoefficients::Ptr coeff(new pcl::ModelCoefficients);
  seg.setOptimizeCoefficients(true);
  seg.setModelType(pcl::SACMODEL_PLANE);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setMaxIterations(prm.plane_iterations);
  seg.setDistanceThreshold(prm.plane_threshold_m);
  seg.setInputCloud(filtered);
  seg.segment(*inliers, *coeff);
  r.ms_plane = sw.elapsedMs();
  r.plane_inliers = inliers->indices.size();
  for (std::size_t k = 0; k < 4 && k < coeff->values.size(); ++k) r.plane[k] = coeff->values[k];

  sw.restart();
  pcl::PointCloud<PointT>::Ptr objects(new pcl::PointCloud<PointT>);
  pcl::ExtractIndices<PointT> ex;
  ex.setInputCloud(filtered);
  ex.setIndices(inliers);
  ex.setNegative(true);
  ex.filter(*objects);
  r.ms_extract = sw.elapsedMs();

  sw.restart();
  pcl::search::KdTree<PointT>::Ptr tree(new pcl::search::KdTree<PointT>);
  tree->setInputCloud(objects);
  std::vector<pcl::PointIndices> clusters;
  pcl::EuclideanClusterExtraction<PointT> ec;
  ec.setClusterTolerance(prm.cluster_tolerance_m);
  ec.setMinClusterSize(prm.min_cluster_size);
  ec.setMaxClusterSize(prm.max_cluster_size);
  ec.setSearchMethod(tree);
  ec.setInputCloud(objects);
  ec.extract(clusters);
  r.ms_cluster = sw.elapsedMs();
  for (const auto& c : clusters) r.cluster_sizes.push_back(c.indices.size());
  std::sort(r.cluster_sizes.rbegin(), r.cluster_sizes.rend());
  return r;
}

}  // namespace naograsp::peers
