// The point filters: NaN removal, crop box, voxel grid and statistical outlier removal (filters.hpp).
#include "naograsp/perception/filters.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "perception/grid_index.hpp"
#include "perception/pixel_rect.hpp"
#include "perception/point_math.hpp"

namespace naograsp::perception {

using detail::dist2;
using detail::dist2f;
using detail::GridIndex;

std::vector<int> removeNaN(const Cloud& cloud) {
  // Branch-free: write every index, advance only past finite points (one pass, no mispredictions at the
  // many NaN/valid boundaries of a depth image).
  std::vector<int> out(cloud.size());
  const Xyz* p = cloud.xyz.data();
  std::size_t m = 0;
  for (int i = 0, n = int(cloud.size()); i < n; ++i) {
    out[m] = i;
    m += p[i].finite() ? 1 : 0;
  }
  out.resize(m);
  return out;
}

std::vector<int> cropBox(const Cloud& cloud, const std::vector<int>& idx, const CropParams& p) {
  if (!p.enabled) return idx;
  std::vector<int> out;
  out.reserve(idx.size());
  for (int i : idx) {
    const Xyz& q = cloud.xyz[i];
    if (q.x >= p.min_m[0] && q.x <= p.max_m[0] && q.y >= p.min_m[1] && q.y <= p.max_m[1] && q.z >= p.min_m[2] &&
        q.z <= p.max_m[2])
      out.push_back(i);
  }
  return out;
}

std::vector<int> voxelGrid(const Cloud& cloud, const std::vector<int>& idx, const VoxelParams& p) {
  if (!p.enabled) return idx;
  GridIndex grid(cloud, idx, p.leaf_size_m);
  const auto& e = grid.entries();
  std::vector<int> out;
  for (std::size_t a = 0; a < e.size();) {
    std::size_t b = a;
    Vec3 mean = Vec3::Zero();
    while (b < e.size() && e[b].key == e[a].key) mean += cloud.xyz[e[b].index].vec(), ++b;
    mean /= double(b - a);
    int best = e[a].index;
    double best_d = std::numeric_limits<double>::infinity();
    for (std::size_t k = a; k < b; ++k) {
      const double dd = (cloud.xyz[e[k].index].vec() - mean).squaredNorm();
      if (dd < best_d) best_d = dd, best = e[k].index;
    }
    out.push_back(best);
    a = b;
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<int> removeOutliers(const Cloud& cloud, const std::vector<int>& idx, const OutlierParams& p) {
  if (!p.enabled || idx.size() < 2) return idx;
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> md(idx.size(), inf);
  if (cloud.organized()) {
    const int W = int(cloud.width), H = int(cloud.height), w = p.window_px;
    std::vector<std::uint8_t> mark(cloud.size(), 0);
    for (int i : idx) mark[std::size_t(i)] = 1;
    const int off[8] = {-W - 1, -W, -W + 1, -1, 1, W - 1, W, W + 1};
    const Xyz* xyz = cloud.xyz.data();
    const std::uint8_t* mk = mark.data();
    detail::RowCursor rc(W);
    for (std::size_t k = 0; k < idx.size(); ++k) {
      const int i = idx[k];
      int x, y;
      rc.at(i, x, y);
      const Xyz& a = xyz[i];
      if (w == 1 && x > 0 && x < W - 1 && y > 0 && y < H - 1) {
        // The common case, branch-free: eight fixed neighbours, distances of unmarked ones selected to 0,
        // square roots in one vector pass.
        float d2[8], on[8];
        for (int m = 0; m < 8; ++m) {
          const int j = i + off[m];
          // Selected by a bit mask (a NaN beside a missing pixel is cleared, not multiplied by 0), which the
          // compiler keeps branch-free; a conditional here becomes a mispredicted branch.
          const float dd = dist2f(a, xyz[j]);
          const std::uint32_t keep = 0u - std::uint32_t(mk[j]);
          std::uint32_t bits;
          std::memcpy(&bits, &dd, 4);
          bits &= keep;
          std::memcpy(&d2[m], &bits, 4);
          on[m] = float(mk[j]);
        }
        float r[8];
        for (int m = 0; m < 8; ++m) r[m] = std::sqrt(d2[m]);
        const float sum = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));  // a tree, not a chain
        const float cnt = ((on[0] + on[1]) + (on[2] + on[3])) + ((on[4] + on[5]) + (on[6] + on[7]));
        md[k] = cnt > 0 ? double(sum) / double(cnt) : inf;
        continue;
      }
      float sum = 0;
      int cnt = 0;
      for (int yy = std::max(0, y - w); yy <= std::min(H - 1, y + w); ++yy)
        for (int xx = std::max(0, x - w); xx <= std::min(W - 1, x + w); ++xx) {
          const int j = yy * W + xx;
          if (j == i || !mark[std::size_t(j)]) continue;
          sum += std::sqrt(dist2f(a, cloud.xyz[std::size_t(j)]));
          ++cnt;
        }
      if (cnt) md[k] = double(sum) / cnt;
    }
  } else {
    GridIndex grid(cloud, idx, p.radius_m);
    const double r2 = p.radius_m * p.radius_m;
    std::vector<double> ds;
    for (std::size_t k = 0; k < idx.size(); ++k) {
      ds.clear();
      const Xyz& q = cloud.xyz[idx[k]];
      grid.forNeighbours(q, [&](int j) {
        if (j == idx[k]) return;
        const double dd = dist2(q, cloud.xyz[j]);
        if (dd <= r2) ds.push_back(dd);
      });
      if (ds.empty()) continue;
      const std::size_t kk = std::min<std::size_t>(ds.size(), std::size_t(p.mean_k));
      std::partial_sort(ds.begin(), ds.begin() + std::ptrdiff_t(kk), ds.end());
      double sum = 0;
      for (std::size_t m = 0; m < kk; ++m) sum += std::sqrt(ds[m]);
      md[k] = sum / double(kk);
    }
  }
  double s = 0, s2 = 0;
  std::size_t n = 0;
  for (double v : md)
    if (std::isfinite(v)) s += v, s2 += v * v, ++n;
  if (n == 0) return {};
  const double mean = s / double(n);
  const double sd = std::sqrt(std::max(0.0, s2 / double(n) - mean * mean));
  const double thr = mean + p.std_mul * sd;
  std::vector<int> out;
  out.reserve(idx.size());
  for (std::size_t k = 0; k < idx.size(); ++k)
    if (md[k] <= thr) out.push_back(idx[k]);
  return out;
}

}  // namespace naograsp::perception
