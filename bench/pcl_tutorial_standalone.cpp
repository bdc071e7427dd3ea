// The stock PCL tutorial pipeline as a PCL user writes it in a program of its own: nothing of naograsp, only
// PCL (https://pcl.readthedocs.io/projects/tutorials/en/latest/cluster_extraction.html): loadPCDFile, then
// removeNaNFromPointCloud, VoxelGrid 1 cm, SACSegmentation (plane, RANSAC, 100 iterations, 1 cm),
// ExtractIndices, EuclideanClusterExtraction (2 cm, 100..25000 points). The cloud is loaded once; each
// repetition runs the pipeline on it and prints the stage times; the median over the repetitions comes last.
// It is the yardstick for the in-project reference (src/perception/pcl_reference.cpp): both must agree.
//   pcl_tutorial_standalone [--reps N] FILE.pcd...
#include <pcl/ModelCoefficients.h>
#include <pcl/filters/extract_indices.h>
#include <pcl/filters/filter.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace {
using PointT = pcl::PointXYZRGBA;
double ms(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}
}  // namespace

int main(int argc, char** argv) {
  int reps = 11;
  std::vector<std::string> files;
  for (int k = 1; k < argc; ++k) {
    if (!std::strcmp(argv[k], "--reps") && k + 1 < argc) reps = std::max(1, std::atoi(argv[++k]));
    else files.push_back(argv[k]);
  }
  if (files.empty()) {
    std::fprintf(stderr, "usage: pcl_tutorial_standalone [--reps N] FILE.pcd...\n");
    return 2;
  }
  std::printf("%-28s %9s %9s %9s %9s %9s %9s  %s\n", "file", "nan_ms", "voxel_ms", "plane_ms", "extract_ms",
              "cluster_ms", "total_ms", "(median of reps; is_dense as loaded)");
  std::vector<double> all_total;
  for (const auto& f : files) {
    pcl::PointCloud<PointT>::Ptr cloud(new pcl::PointCloud<PointT>);
    if (pcl::io::loadPCDFile(f, *cloud) != 0) {
      std::fprintf(stderr, "%s: PCL cannot load it\n", f.c_str());
      return 2;
    }
    std::vector<double> t_nan, t_vox, t_plane, t_ex, t_cl, t_tot;
    std::size_t n_clusters = 0;
    for (int r = 0; r < reps; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      pcl::PointCloud<PointT>::Ptr finite(new pcl::PointCloud<PointT>);
      pcl::Indices idx;
      pcl::removeNaNFromPointCloud(*cloud, *finite, idx);
      const auto t1 = std::chrono::steady_clock::now();
      pcl::PointCloud<PointT>::Ptr filtered(new pcl::PointCloud<PointT>);
      pcl::VoxelGrid<PointT> vg;
      vg.setInputCloud(finite);
      vg.setLeafSize(0.01f, 0.01f, 0.01f);
      vg.filter(*filtered);
      const auto t2 = std::chrono::steady_clock::now();
      pcl::SACSegmentation<PointT> seg;
      pcl::PointIndices::Ptr inliers(new pcl::PointIndices);
      pcl::ModelCoefficients::Ptr coeff(new pcl::ModelCoefficients);
      seg.setOptimizeCoefficients(true);
      seg.setModelType(pcl::SACMODEL_PLANE);
      seg.setMethodType(pcl::SAC_RANSAC);
      seg.setMaxIterations(100);
      seg.setDistanceThreshold(0.01);
      seg.setInputCloud(filtered);
      seg.segment(*inliers, *coeff);
      const auto t3 = std::chrono::steady_clock::now();
      pcl::PointCloud<PointT>::Ptr objects(new pcl::PointCloud<PointT>);
      pcl::ExtractIndices<PointT> ex;
      ex.setInputCloud(filtered);
      ex.setIndices(inliers);
      ex.setNegative(true);
      ex.filter(*objects);
      const auto t4 = std::chrono::steady_clock::now();
      pcl::search::KdTree<PointT>::Ptr tree(new pcl::search::KdTree<PointT>);
      tree->setInputCloud(objects);
      std::vector<pcl::PointIndices> clusters;
      pcl::EuclideanClusterExtraction<PointT> ec;
      ec.setClusterTolerance(0.02);
      ec.setMinClusterSize(100);
      ec.setMaxClusterSize(25000);
      ec.setSearchMethod(tree);
      ec.setInputCloud(objects);
      ec.extract(clusters);
      const auto t5 = std::chrono::steady_clock::now();
      n_clusters = clusters.size();
      t_nan.push_back(ms(t0, t1)), t_vox.push_back(ms(t1, t2)), t_plane.push_back(ms(t2, t3));
      t_ex.push_back(ms(t3, t4)), t_cl.push_back(ms(t4, t5)), t_tot.push_back(ms(t0, t5));
    }
    const std::string name = f.substr(f.find_last_of('/') + 1);
    std::printf("%-28s %9.2f %9.2f %9.2f %9.2f %9.2f %9.2f  is_dense=%d points=%zu clusters=%zu\n", name.c_str(),
                median(t_nan), median(t_vox), median(t_plane), median(t_ex), median(t_cl), median(t_tot),
                int(cloud->is_dense), cloud->size(), n_clusters);
    all_total.push_back(median(t_tot));
  }
  std::printf("median total over %zu files: %.2f ms\n", all_total.size(), median(all_total));
  return 0;
}
