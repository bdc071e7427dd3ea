// Euclidean clustering by union-find over pixel windows or a hash grid (clusters.hpp).
#include "naograsp/perception/clusters.hpp"

#include <algorithm>
#include <cstdint>
#include <memory>

#include "perception/grid_index.hpp"
#include "perception/pixel_rect.hpp"
#include "perception/point_math.hpp"

namespace naograsp::perception {

using detail::dist2f;
using detail::GridIndex;

namespace {

/// Connected components of `idx` by union-find: points closer than `tol2` (squared) among the candidates
/// that `neighbours(i, f)` passes to `f` are connected. Every edge needs to be offered from one end only,
/// so organized clouds pass just the half window before the pixel (raster order). Appends the components of
/// accepted size to `out`, each in ascending index order when `idx` is, in order of their smallest member.
template <class Neighbours>
void connectedClusters(const Cloud& cloud, const std::vector<int>& idx, double tol2, const ClusterParams& p,
                       const Neighbours& neighbours, std::vector<std::vector<int>>& out) {
  const std::size_t n = cloud.size();
  std::vector<std::uint8_t> member(n, 0);  // 0: not a member, 1: member, 2: member and a counted root
  for (int i : idx) member[std::size_t(i)] = 1;
  // Parent links, written for members only (so left uninitialised); a root is its component's smallest index.
  std::unique_ptr<int[]> parent(new int[n]);
  for (int i : idx) parent[std::size_t(i)] = i;
  auto find = [&](int a) {
    while (parent[std::size_t(a)] != a) {
      const int up = parent[std::size_t(parent[std::size_t(a)])];
      parent[std::size_t(a)] = up;
      a = up;
    }
    return a;
  };
  const float ftol2 = float(tol2);
  for (int i : idx) {
    const Xyz& a = cloud.xyz[std::size_t(i)];
    int ri = -1;  // root of i, found at the first link
    neighbours(i, [&](int j) {
      if (!member[std::size_t(j)] || dist2f(a, cloud.xyz[std::size_t(j)]) > ftol2) return;
      if (ri < 0) ri = find(i);
      const int rj = find(j);
      if (ri < rj) parent[std::size_t(rj)] = ri;
      else if (rj < ri) parent[std::size_t(ri)] = rj, ri = rj;
    });
  }
  // Number the components in order of their smallest member (the root), then collect in idx order.
  std::unique_ptr<int[]> slot(new int[n]);  // per root: its component number
  std::vector<int> sizes;
  std::vector<int> roots;
  for (int i : idx) {
    const int r = find(i);
    parent[std::size_t(i)] = r;
    if (member[std::size_t(r)] != 2) member[std::size_t(r)] = 2, roots.push_back(r);
  }
  std::sort(roots.begin(), roots.end());
  sizes.assign(roots.size(), 0);
  for (std::size_t c = 0; c < roots.size(); ++c) slot[std::size_t(roots[c])] = int(c);
  for (int i : idx) ++sizes[std::size_t(slot[std::size_t(parent[std::size_t(i)])])];
  std::vector<int> place(roots.size(), -1);
  const std::size_t first = out.size();
  for (std::size_t c = 0; c < roots.size(); ++c)
    if (sizes[c] >= p.min_points && sizes[c] <= p.max_points) {
      place[c] = int(out.size());
      out.emplace_back();
      out.back().reserve(std::size_t(sizes[c]));
    }
  for (int i : idx) {
    const int k = place[std::size_t(slot[std::size_t(parent[std::size_t(i)])])];
    if (k >= 0) out[std::size_t(k)].push_back(i);
  }
  if (!std::is_sorted(idx.begin(), idx.end()))
    for (std::size_t k = first; k < out.size(); ++k) std::sort(out[k].begin(), out[k].end());
}

}  // namespace

std::vector<std::vector<int>> euclideanClusters(const Cloud& cloud, const std::vector<int>& idx,
                                                const ClusterParams& p) {
  std::vector<std::vector<int>> out;
  const double tol2 = p.tolerance_m * p.tolerance_m;
  if (cloud.organized()) {
    // Neighbours are the pixels of the (2w+1)^2 window: no search structure needed. Only the half window
    // before the pixel in raster order (rows above, and the left part of its own row) is offered.
    const int W = int(cloud.width), w = p.window_px;
    detail::RowCursor rc(W);
    connectedClusters(cloud, idx, tol2, p,
                      [&](int i, const auto& visit) {
                        int x, y;
                        rc.at(i, x, y);
                        const int x0 = std::max(0, x - w), x1 = std::min(W - 1, x + w);
                        for (int yy = std::max(0, y - w); yy < y; ++yy)
                          for (int xx = x0; xx <= x1; ++xx) visit(yy * W + xx);
                        for (int xx = x0; xx < x; ++xx) visit(y * W + xx);
                      },
                      out);
  } else {
    GridIndex grid(cloud, idx, p.tolerance_m);
    connectedClusters(cloud, idx, tol2, p,
                      [&](int i, const auto& visit) {
                        grid.forNeighbours(cloud.xyz[std::size_t(i)], [&](int j) {
                          if (j < i) visit(j);
                        });
                      },
                      out);
  }
  // Largest first; ties by first index, so the order never depends on anything but the data.
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.size() > b.size(); });
  return out;
}

}  // namespace naograsp::perception
