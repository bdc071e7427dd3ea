// The geometric stages of the perception pipeline and its driver. Organized clouds are handled as images
// (neighbours are pixels); unorganized clouds use a sorted hash grid. See pipeline.hpp for the stage list.
#include "naograsp/perception/pipeline.hpp"
#include "perception/grid_index.hpp"
#include "perception/pixel_rect.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>
#include <cstdio>
#include <cstring>

#include "naograsp/core/timer.hpp"

namespace naograsp::perception {

namespace {

using detail::GridIndex;

double dist2(const Xyz& a, const Xyz& b) {
  const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  return dx * dx + dy * dy + dz * dz;
}

// Squared distance in float (the inner loops' precision).
float dist2f(const Xyz& a, const Xyz& b) {
  const float dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  return dx * dx + dy * dy + dz * dz;
}

std::size_t quantileRank(std::size_t n, double q) {
  return std::min(n - 1, static_cast<std::size_t>(q * double(n - 1) + 0.5));
}

// The q-quantile of v; reorders v (a permutation, so several quantiles may be taken in turn).
double percentile(std::vector<double>& v, double q) {
  if (v.empty()) return 0;
  const std::size_t k = quantileRank(v.size(), q);
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
  return v[k];
}

// The q0- and q1-quantiles of v (q0 <= q1), the same values as two percentile() calls: the second
// selection runs on the part above the first rank only.
std::pair<double, double> percentiles(std::vector<double>& v, double q0, double q1) {
  if (v.empty()) return {0, 0};
  const std::size_t k0 = quantileRank(v.size(), q0), k1 = quantileRank(v.size(), q1);
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k0), v.end());
  if (k1 > k0) std::nth_element(v.begin() + std::ptrdiff_t(k0) + 1, v.begin() + std::ptrdiff_t(k1), v.end());
  return {v[k0], v[k1]};
}

// Least-squares plane through the points of `idx` within `thr` of (n, d); returns false if too few.
bool refinePlane(const Cloud& c, const std::vector<int>& idx, double thr, Vec3& n, double& d) {
  // Accumulate around a reference point to keep the covariance numerically clean. Plain scalar sums (the
  // six distinct moments): an Eigen matrix accumulator here round-trips through memory on every point.
  const Vec3 ref = -d * n;
  const double nx = n.x(), ny = n.y(), nz = n.z(), rx = ref.x(), ry = ref.y(), rz = ref.z();
  double sx = 0, sy = 0, sz = 0, sxx = 0, sxy = 0, sxz = 0, syy = 0, syz = 0, szz = 0;
  std::size_t count = 0;
  for (int i : idx) {
    const Xyz& p = c.xyz[std::size_t(i)];
    const double px = p.x, py = p.y, pz = p.z;
    if (std::abs(nx * px + ny * py + nz * pz + d) >= thr) continue;
    const double qx = px - rx, qy = py - ry, qz = pz - rz;
    sx += qx, sy += qy, sz += qz;
    sxx += qx * qx, sxy += qx * qy, sxz += qx * qz, syy += qy * qy, syz += qy * qz, szz += qz * qz;
    ++count;
  }
  if (count < 3) return false;
  const double inv = 1.0 / double(count);
  const Vec3 mean(sx * inv, sy * inv, sz * inv);
  Eigen::Matrix3d S;
  S << sxx, sxy, sxz, sxy, syy, syz, sxz, syz, szz;
  const Eigen::Matrix3d cov = S * inv - mean * mean.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  Vec3 nn = es.eigenvectors().col(0).normalized();
  if (nn.dot(n) < 0) nn = -nn;
  n = nn;
  d = -n.dot(mean + ref);
  return true;
}

}  // namespace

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

Result<PlaneFit> fitPlane(const Cloud& cloud, const std::vector<int>& idx, const PlaneParams& p, Rng& rng) {
  return fitPlane(cloud, idx, p, rng, nullptr, nullptr);
}

Result<PlaneFit> fitPlane(const Cloud& cloud, const std::vector<int>& idx, const PlaneParams& p, Rng& rng,
                          const AboveParams* above_params, std::vector<int>* above_out) {
  if (idx.size() < 3) return Result<PlaneFit>::failure(Status::kNotFound, "fewer than 3 points to fit a plane to");
  // RANSAC scores hypotheses on a random subsample; the winner is refined on every candidate point.
  // The sample as a struct of arrays: hypotheses are scored over it in single precision, vectorised.
  const std::size_t ns = std::min<std::size_t>(idx.size(), std::size_t(p.max_samples));
  std::vector<float> sx(ns), sy(ns), sz(ns);
  for (std::size_t k = 0; k < ns; ++k) {
    const std::size_t pick = ns == idx.size() ? k : std::size_t(rng.uniformInt(0, std::int64_t(idx.size()) - 1));
    const Xyz& q = cloud.xyz[std::size_t(idx[pick])];
    sx[k] = q.x, sy[k] = q.y, sz[k] = q.z;
  }
  auto sample = [&](std::size_t k) { return Vec3(sx[k], sy[k], sz[k]); };
  const double thr = p.distance_threshold_m;
  int best_count = 0;
  Vec3 best_n = Vec3::UnitZ();
  double best_d = 0;
  for (int it = 0; it < p.iterations; ++it) {
    const Vec3 a = sample(std::size_t(rng.uniformInt(0, std::int64_t(ns) - 1)));
    const Vec3 b = sample(std::size_t(rng.uniformInt(0, std::int64_t(ns) - 1)));
    const Vec3 c = sample(std::size_t(rng.uniformInt(0, std::int64_t(ns) - 1)));
    Vec3 n = (b - a).cross(c - a);
    const double len = n.norm();
    if (len < 1e-9) continue;
    n /= len;
    const double d = -n.dot(a);
    const float fx = float(n.x()), fy = float(n.y()), fz = float(n.z()), fd = float(d), ft = float(thr);
    int count = 0;
    for (std::size_t k = 0; k < ns; ++k) count += std::abs(fx * sx[k] + fy * sy[k] + fz * sz[k] + fd) < ft ? 1 : 0;
    if (count > best_count) best_count = count, best_n = n, best_d = d;
  }
  if (best_count < 3) return Result<PlaneFit>::failure(Status::kNotFound, "RANSAC found no plane hypothesis");
  PlaneFit fit;
  fit.normal = best_n;
  fit.d = best_d;
  // Least-squares refinement with a shrinking band: a wide band lets the rim of perpendicular faces (the
  // table's front edge, object bottoms) pull the plane; the final band is 2 x the inlier RMS.
  // Refinement runs on an evenly strided subset of ~8k points (accurate to far below the noise).
  std::vector<int> sub;
  const std::size_t stride = std::max<std::size_t>(1, idx.size() / 8000);
  sub.reserve(idx.size() / stride + 1);
  for (std::size_t k = 0; k < idx.size(); k += stride) sub.push_back(idx[k]);
  double band = thr;
  for (int pass = 0; pass < 3; ++pass) {
    if (!refinePlane(cloud, sub, band, fit.normal, fit.d)) break;
    double s2 = 0;
    std::size_t m = 0;
    for (int i : sub) {
      const double h = fit.height(cloud.xyz[i].vec());
      if (std::abs(h) < band) s2 += h * h, ++m;
    }
    const double rms = m ? std::sqrt(s2 / double(m)) : thr;
    band = pass == 0 ? 0.5 * thr : std::min(band, std::max(2.0 * rms, 0.1 * thr));
  }
  // The final pass touches every point: single precision (heights of a few mm at ranges of metres lose
  // nothing), a reserved inlier list, and optionally the above-plane band from the same pass. Facing the
  // sensor, the orientation is known before the pass; facing the objects it depends on the counts, so both
  // bands are collected and one is kept.
  // "auto": toward the sensor for organized clouds, and for unorganized ones whose origin (the sensor of a
  // camera-frame capture) lies clearly off the plane; a cloud in a table frame (origin on the table) takes
  // the side with more points. Counting sides in a camera-frame capture can flip the normal when the
  // table's own sides outnumber the objects.
  const bool toward_sensor = p.normal_toward == NormalToward::kSensor ||
                             (p.normal_toward == NormalToward::kAuto && (cloud.organized() || std::abs(fit.d) > 0.2));
  if (toward_sensor && fit.d < 0) fit.normal = -fit.normal, fit.d = -fit.d;
  double ss = 0;
  std::size_t above = 0, below = 0;
  std::vector<int> band_neg;  // the band on the other side (objects orientation only)
  {
    const float nx = float(fit.normal.x()), ny = float(fit.normal.y()), nz = float(fit.normal.z());
    const float fd = float(fit.d), fthr = float(thr);
    const float lo = above_params ? float(above_params->min_height_m) : 0.0f;
    const float hi = above_params ? float(above_params->max_height_m) : 0.0f;
    const bool want_pos = above_out != nullptr, want_neg = above_out != nullptr && !toward_sensor;
    // Every output list is written at its end and advanced only when the point belongs (branch-free: the
    // band's many boundaries in a depth image would mispredict a push_back).
    if (above_out) above_out->assign(idx.size(), 0);
    if (want_neg) band_neg.assign(idx.size(), 0);
    int* pos = above_out ? above_out->data() : nullptr;
    int* neg = want_neg ? band_neg.data() : nullptr;
    std::size_t n_pos = 0, n_neg = 0;
    fit.inliers.resize(idx.size());
    std::size_t m = 0;
    // By blocks: the heights first (the only gather), then the sums over the block (straight selects the
    // compiler vectorises), then the output lists (scalar, branch-free). Each pass is short and in L1.
    constexpr std::size_t kBlock = 512;
    float hb[kBlock];
    const int* ip = idx.data();
    const Xyz* xyz = cloud.xyz.data();
    int* inl = fit.inliers.data();
    const std::size_t n_idx = idx.size();
    for (std::size_t k0 = 0; k0 < n_idx; k0 += kBlock) {
      const std::size_t nb = std::min(n_idx - k0, kBlock);
      for (std::size_t t = 0; t < nb; ++t) {
        const Xyz& q = xyz[ip[k0 + t]];
        hb[t] = nx * q.x + ny * q.y + nz * q.z + fd;
      }
      float sq[8] = {0, 0, 0, 0, 0, 0, 0, 0};  // eight lanes: no add-latency chain, and vectorisable
      std::uint32_t up[8] = {0, 0, 0, 0, 0, 0, 0, 0};
      std::size_t t = 0;
      for (; t + 8 <= nb; t += 8)
        for (int l = 0; l < 8; ++l) {
          const float h = hb[t + std::size_t(l)];
          const bool in = std::abs(h) < fthr;
          sq[l] += in ? h * h : 0.0f;
          up[l] += (!in && h > 0) ? 1u : 0u;
        }
      for (; t < nb; ++t) {
        const float h = hb[t];
        const bool in = std::abs(h) < fthr;
        sq[0] += in ? h * h : 0.0f;
        up[0] += (!in && h > 0) ? 1u : 0u;
      }
      for (int l = 0; l < 8; ++l) ss += double(sq[l]), above += up[l];
      for (std::size_t t = 0; t < nb; ++t) {
        const float h = hb[t];
        const int i = ip[k0 + t];
        inl[m] = i;
        m += std::abs(h) < fthr ? 1 : 0;
        if (want_pos) pos[n_pos] = i, n_pos += (h > lo && h < hi) ? 1 : 0;
        if (want_neg) neg[n_neg] = i, n_neg += (-h > lo && -h < hi) ? 1 : 0;
      }
    }
    below = n_idx - m - above;
    fit.inliers.resize(m);
    if (above_out) above_out->resize(n_pos);
    if (want_neg) band_neg.resize(n_neg);
  }
  const double need = p.min_inlier_fraction * double(idx.size());
  if (double(fit.inliers.size()) < need || fit.inliers.size() < 3)
    return Result<PlaneFit>::failure(Status::kNotFound, "no plane: best has " + std::to_string(fit.inliers.size()) +
                                                            " inliers of " + std::to_string(idx.size()) +
                                                            " points (need " + std::to_string(std::size_t(need)) + ")");
  fit.rms_m = std::sqrt(ss / double(fit.inliers.size()));
  if (!toward_sensor && below > above) {
    fit.normal = -fit.normal, fit.d = -fit.d;
    if (above_out) above_out->swap(band_neg);
  }
  return fit;
}

std::vector<int> abovePlane(const Cloud& cloud, const std::vector<int>& idx, const PlaneFit& plane,
                            const AboveParams& p) {
  const float nx = float(plane.normal.x()), ny = float(plane.normal.y()), nz = float(plane.normal.z());
  const float fd = float(plane.d), lo = float(p.min_height_m), hi = float(p.max_height_m);
  std::vector<int> out;
  out.reserve(idx.size() / 4);
  for (int i : idx) {
    const Xyz& q = cloud.xyz[std::size_t(i)];
    const float h = nx * q.x + ny * q.y + nz * q.z + fd;
    if (h > lo && h < hi) out.push_back(i);
  }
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

Result<int> selectTarget(const Cloud& cloud, const std::vector<std::vector<int>>& clusters, const TargetParams& p) {
  std::vector<int> ok;
  for (std::size_t k = 0; k < clusters.size(); ++k)
    if (int(clusters[k].size()) >= p.min_points) ok.push_back(int(k));
  if (ok.empty())
    return Result<int>::failure(Status::kNotFound, "no target: no candidate cluster has >= " +
                                                       std::to_string(p.min_points) + " points");
  if (p.use_hint) {
    const Vec3 hint(p.hint_m[0], p.hint_m[1], p.hint_m[2]);
    int best = ok[0];
    double best_d = std::numeric_limits<double>::infinity();
    for (int k : ok) {
      Vec3 c = Vec3::Zero();
      for (int i : clusters[std::size_t(k)]) c += cloud.xyz[i].vec();
      c /= double(clusters[std::size_t(k)].size());
      const double d = (c - hint).norm();
      if (d < best_d) best_d = d, best = k;
    }
    return best;
  }
  // `clusters` is sorted largest first.
  if (ok.size() > 1 && double(clusters[std::size_t(ok[1])].size()) >= p.ambiguity_ratio * double(clusters[std::size_t(ok[0])].size()))
    return Result<int>::failure(Status::kInvalidInput,
                                "several equal candidates (" + std::to_string(clusters[std::size_t(ok[0])].size()) +
                                    " and " + std::to_string(clusters[std::size_t(ok[1])].size()) +
                                    " points); give a hint (target.hint_m) or a narrower colour range");
  return ok[0];
}

namespace {
// The selection rule in words, for the report: which rule decided, and by how much.
std::string selectionReason(const Cloud& cloud, const std::vector<std::vector<int>>& c, int pick, const TargetParams& p) {
  std::size_t n_ok = 0;
  for (const auto& k : c) n_ok += int(k.size()) >= p.min_points ? 1 : 0;
  const std::size_t mine = c[std::size_t(pick)].size();
  char buf[256];
  if (p.use_hint) {
    Vec3 m = Vec3::Zero();
    for (int i : c[std::size_t(pick)]) m += cloud.xyz[std::size_t(i)].vec();
    m /= double(mine);
    const double d = (m - Vec3(p.hint_m[0], p.hint_m[1], p.hint_m[2])).norm();
    std::snprintf(buf, sizeof buf, "hint: nearest of %zu candidates to the hint (%.0f mm away, %zu colour points)", n_ok,
                  1000 * d, mine);
  } else if (n_ok <= 1) {
    std::snprintf(buf, sizeof buf, "only candidate of the colour (%zu points)", mine);
  } else {
    std::size_t next = 0;
    for (std::size_t k = 0; k < c.size(); ++k)
      if (int(k) != pick && int(c[k].size()) >= p.min_points) next = std::max(next, c[k].size());
    std::snprintf(buf, sizeof buf, "largest of %zu candidates of the colour (%zu points; next %zu = %.0f %%, ambiguous "
                  "from %.0f %%)", n_ok, mine, next, 100.0 * double(next) / double(mine), 100.0 * p.ambiguity_ratio);
  }
  return buf;
}
}  // namespace

namespace {

// Algebraic circle fit (Kasa 1976) to 2-D points: centre, radius and RMS radial residual.
bool fitCircle(const std::vector<Eigen::Vector2d>& p, Eigen::Vector2d& c, double& r, double& rms) {
  if (p.size() < 6) return false;
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (const auto& q : p) m += q;
  m /= double(p.size());
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const auto& q0 : p) {
    const Eigen::Vector2d q = q0 - m;
    const Eigen::Vector3d row(q.x(), q.y(), 1.0);
    const double z = q.squaredNorm();
    A += row * row.transpose();
    b += row * z;
  }
  const Eigen::Vector3d s = A.ldlt().solve(b);
  if (!s.allFinite()) return false;
  c = Eigen::Vector2d(0.5 * s.x(), 0.5 * s.y());
  const double r2 = s.z() + c.squaredNorm();
  if (!(r2 > 0)) return false;
  r = std::sqrt(r2);
  double ss = 0;
  for (const auto& q : p) {
    const double e = (q - m - c).norm() - r;
    ss += e * e;
  }
  rms = std::sqrt(ss / double(p.size()));
  c += m;
  return true;
}

}  // namespace

TargetEstimate estimateTarget(const Cloud& cloud, const std::vector<int>& idx, const PlaneFit& plane,
                              const CenterParams& p) {
  TargetEstimate t;
  t.indices = idx;
  if (idx.empty()) {
    t.center_reason = "no target points";
    return t;
  }
  for (int i : idx) t.centroid += cloud.xyz[i].vec();
  t.centroid /= double(idx.size());
  // Plane frame: n up, dv the viewing direction along the plane, lat across it.
  const Vec3 n = plane.normal;
  Vec3 dv = t.centroid - n * n.dot(t.centroid);
  if (dv.norm() < 1e-6) dv = n.unitOrthogonal();
  dv.normalize();
  const Vec3 lat = n.cross(dv).normalized();
  std::vector<double> a, b, h;
  a.reserve(idx.size()), b.reserve(idx.size()), h.reserve(idx.size());
  for (int i : idx) {
    const Vec3 q = cloud.xyz[i].vec();
    a.push_back(dv.dot(q));
    b.push_back(lat.dot(q));
    h.push_back(plane.height(q));
  }
  // The visible front of the footprint: per 5 mm lateral bin, the point nearest the sensor (before the
  // percentiles below reorder a and b). A round object's front is an arc, a box's a line or an L.
  std::vector<Eigen::Vector2d> front;
  {
    double bmin = *std::min_element(b.begin(), b.end()), bmax = *std::max_element(b.begin(), b.end());
    const double bin = 0.005;
    const int nb = std::min(400, int((bmax - bmin) / bin) + 1);
    std::vector<double> amin(std::size_t(nb), std::numeric_limits<double>::infinity());
    std::vector<int> cnt(std::size_t(nb), 0);
    for (std::size_t k = 0; k < a.size(); ++k) {
      const int q = std::clamp(int((b[k] - bmin) / bin), 0, nb - 1);
      amin[std::size_t(q)] = std::min(amin[std::size_t(q)], a[k]);
      cnt[std::size_t(q)]++;
    }
    for (int q = 1; q + 1 < nb; ++q)  // the outermost bins hold silhouette noise
      if (cnt[std::size_t(q)] >= 3) front.emplace_back(bmin + (q + 0.5) * bin, amin[std::size_t(q)]);
  }
  Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
  double ma = 0, mb = 0;
  for (std::size_t k = 0; k < a.size(); ++k) ma += a[k], mb += b[k];
  ma /= double(a.size()), mb /= double(a.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    const Eigen::Vector2d v(a[k] - ma, b[k] - mb);
    C += v * v.transpose();
  }
  const double q0 = p.edge_percentile, q1 = 1.0 - p.edge_percentile;
  const auto [a_lo, a_hi] = percentiles(a, q0, q1);
  const auto [b_lo, b_hi] = percentiles(b, q0, q1);
  const auto [h_q0, h_q1] = percentiles(h, q0, q1);
  const double h_top = std::max(0.0, h_q1);
  const double h_bottom = std::max(0.0, h_q0);
  const double width = b_hi - b_lo;
  t.height_m = h_top;
  auto fallback = [&](const std::string& why) {
    t.center = t.centroid;
    t.center_model = "visible_centroid";
    t.center_reason = why;
  };
  // The bottom: an object standing on the plane has lost only its lowest band (below above.min_height_m);
  // one resting on something else (a stacked box) or with its foot hidden starts where it is first seen.
  const bool on_plane = h_bottom < 0.03;
  const double h_base = on_plane ? 0.0 : h_bottom;
  const double h_c = 0.5 * (h_base + h_top);
  double a_c = 0, b_c = 0;
  if (idx.size() < 30 || width < 0.01 || h_top - h_base < 0.01) {
    fallback("shape unclear: " + std::to_string(idx.size()) + " points, " + std::to_string(int(1000 * width)) +
             " mm wide, " + std::to_string(int(1000 * (h_top - h_base))) + " mm tall");
  } else {
    // Cylinder: the front is an arc of a circle about as wide as the visible width whose centre lies
    // behind the arc. Otherwise a box: the hidden extent along the view is the observed extent, or the
    // lateral width when the observed depth is shorter (the top face was not seen to its back edge).
    Eigen::Vector2d cc;
    double r = 0, rms = 0;
    double mean_front = 0;
    for (const auto& f : front) mean_front += f.y();
    if (!front.empty()) mean_front /= double(front.size());
    const bool circle = fitCircle(front, cc, r, rms);
    // The diameter may exceed the visible width (the arc near the silhouette is seen edge-on and lost),
    // never fall much below it.
    const bool cylinder = circle && front.size() >= 8 && 2 * r > 0.8 * width && 2 * r < 1.5 * width &&
                          rms < std::max(0.002, 0.03 * r) && cc.y() > mean_front;
    // A box's front face (a straight line) or corner (an L) fits a line or two far better than an arc;
    // compare with the best straight line, so a box seen face-on is never taken for a big cylinder.
    double line_rms = std::numeric_limits<double>::infinity();
    if (front.size() >= 3) {
      Eigen::Vector2d m = Eigen::Vector2d::Zero();
      for (const auto& f : front) m += f;
      m /= double(front.size());
      Eigen::Matrix2d S = Eigen::Matrix2d::Zero();
      for (const auto& f : front) S += (f - m) * (f - m).transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(S);
      line_rms = std::sqrt(std::max(0.0, es.eigenvalues()(0)) / double(front.size()));
    }
    if (cylinder && rms < 0.5 * line_rms) {
      b_c = cc.x(), a_c = cc.y();
      t.center_model = "cylinder";
      char buf[160];
      std::snprintf(buf, sizeof buf, "front is an arc: radius %.1f mm (visible width %.1f mm), arc RMS %.1f mm vs "
                    "line RMS %.1f mm", 1000 * r, 1000 * width, 1000 * rms, 1000 * line_rms);
      t.center_reason = buf;
    } else {
      a_c = (a_hi - a_lo) < width ? a_lo + 0.5 * width : 0.5 * (a_lo + a_hi);
      b_c = 0.5 * (b_lo + b_hi);
      t.center_model = "box";
      t.center_reason = (a_hi - a_lo) < width ? "box: hidden depth taken as the visible width (square footprint)"
                                              : "box: footprint seen to its back (observed extents)";
      char buf[200];
      if (circle)
        std::snprintf(buf, sizeof buf, "; not a cylinder: front arc radius %.1f mm for a visible width of %.1f mm, arc "
                      "RMS %.1f mm vs line RMS %.1f mm over %zu bins", 1000 * r, 1000 * width, 1000 * rms,
                      1000 * line_rms, front.size());
      else
        std::snprintf(buf, sizeof buf, "; not a cylinder: no arc fits the front (%zu bins)", front.size());
      t.center_reason += buf;
    }
    if (!on_plane) t.center_reason += "; bottom not on the plane (rests on something or hidden): from its lowest visible point";
    // Sanity: the centre lies behind the visible front and no farther than the farthest plausible extent.
    const double far = a_lo + std::max(width, a_hi - a_lo);
    if (a_c < a_lo - 1e-3 || a_c > far + 1e-3 || b_c < b_lo - 1e-3 || b_c > b_hi + 1e-3) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "%s centre outside the plausible footprint (depth %.0f mm behind the front, "
                    "allowed 0..%.0f): shape unclear", t.center_model.c_str(), 1000 * (a_c - a_lo), 1000 * (far - a_lo));
      fallback(buf);
    } else {
      // n.p + d = h  ->  component along n is h - d.
      t.center = a_c * dv + b_c * lat + (h_c - plane.d) * n;
    }
  }
  const double hc_used = plane.height(t.center);
  t.grasp_point = t.center + (h_base + p.grasp_height_fraction * (h_top - h_base) - hc_used) * n;
  // Oriented box: footprint principal axes in the plane, extents mirrored about the estimated centre.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C);
  const Eigen::Vector2d e1 = es.eigenvectors().col(1);
  Vec3 ax1 = (e1.x() * dv + e1.y() * lat).normalized();
  Vec3 ax2 = n.cross(ax1).normalized();
  std::vector<double> u1, u2;
  for (int i : idx) {
    const Vec3 q = cloud.xyz[i].vec() - t.center;
    u1.push_back(std::abs(ax1.dot(q)));
    u2.push_back(std::abs(ax2.dot(q)));
  }
  t.box.center = t.center;
  t.box.axes.col(0) = ax1;
  t.box.axes.col(1) = ax2;
  t.box.axes.col(2) = n;
  t.box.size_m = Vec3(2 * percentile(u1, q1), 2 * percentile(u2, q1), h_top - h_base);
  return t;
}

namespace {
template <class T>
Result<PerceptionResult> stageFail(const std::string& stage, const Result<T>& r) {
  return Result<PerceptionResult>::failure(r.status(), "stage " + stage + ": " + r.message());
}
}  // namespace

Result<PerceptionResult> runPipeline(const Cloud& cloud, const PerceptionConfig& cfg) {
  PerceptionResult res;
  Stopwatch total, sw;
  auto lap = [&](const char* name) {
    res.timing.push_back({name, sw.elapsedMs()});
    sw.restart();
  };
  auto fail = [](Status s, const std::string& stage, const std::string& why) {
    return Result<PerceptionResult>::failure(s, "stage " + stage + ": " + why);
  };
  if (cloud.empty()) return fail(Status::kInvalidInput, "nan_removal", "the cloud has no points");
  std::vector<int> idx = removeNaN(cloud);
  lap("nan_removal");
  if (idx.empty()) return fail(Status::kInvalidInput, "nan_removal", "every point is NaN");
  if (cfg.crop.enabled) idx = cropBox(cloud, idx, cfg.crop);  // (disabled, it would return a copy)
  lap("crop");
  if (idx.empty()) return fail(Status::kNotFound, "crop", "no point inside the crop box");
  if (!cloud.organized()) idx = voxelGrid(cloud, idx, cfg.voxel);
  lap("voxel");
  Rng rng(cfg.seed);
  std::vector<int> above;  // stage 5 (abovePlane) comes out of the plane's final pass over the points
  auto plane = fitPlane(cloud, idx, cfg.plane, rng, &cfg.above, &above);
  res.filtered = std::move(idx);  // not needed after the plane (moved, not copied: 200k indices)
  lap("plane");
  if (!plane) return stageFail("plane", plane);
  res.plane = std::move(plane.value());
  above = removeOutliers(cloud, above, cfg.outliers);
  lap("outliers");
  if (above.empty()) return fail(Status::kNotFound, "above_plane", "no point above the plane (no objects)");
  res.above = above;
  res.clusters = euclideanClusters(cloud, above, cfg.cluster);
  lap("clusters");
  res.used_color = cfg.color.mode != ColorMode::kNone;
  std::vector<std::uint8_t> hsv;  // of the above-plane points, computed once for all colour stages
  GrowDomain domain;               // where the target may grow, with the object boundaries
  if (!res.used_color) {
    res.candidates = res.clusters;
  } else {
    if (!cloud.hasColor())
      return fail(Status::kInvalidInput, "color", "the cloud has no rgb/rgba field (colour segmentation asked; "
                                                  "use color.mode: none)");
    hsv = hsvOfPoints(cloud, above);
    if (cfg.color.mode == ColorMode::kRange) {
      res.hsv = cfg.color.range;
    } else {
      auto r = chooseHsvRange(cloud, above, cfg.color, &hsv);
      if (!r) return stageFail("color", r);
      res.hsv = r.value();
    }
    std::vector<int> sel = segmentColor(cloud, above, res.hsv, cloud.organized() ? &res.mask : nullptr, &hsv);
    lap("color");
    if (cloud.organized()) {
      sel = filterMask(cloud, res.mask, above, cfg.mask);
      lap("mask_filter");
    }
    if (sel.empty()) return fail(Status::kNotFound, "color", "no above-plane point has a colour in " + res.hsv.toString());
    if (cfg.grow.enabled) {
      // Object boundaries first: colour candidates never span a concave crease (a box of the same hue
      // resting on the target's top, a can on a bowl).
      domain = buildGrowDomain(cloud, above, hsv, &res.plane, cfg.grow);
      lap("boundaries");
    }
    res.candidates = euclideanClusters(cloud, sel, cfg.cluster);
    lap("color_clusters");
  }
  auto pick = selectTarget(cloud, res.candidates, cfg.target);
  if (!pick) return stageFail("target", pick);
  std::vector<int> chosen = res.candidates[std::size_t(pick.value())];
  res.selection_reason = selectionReason(cloud, res.candidates, pick.value(), cfg.target);
  if (res.used_color && cfg.grow.enabled) {
    if (domain.cache) {
      // The seed never spans an object boundary: of the chosen colour region cut at the concave creases,
      // the largest piece (a box of a similar hue resting on the target's top stays out).
      std::vector<int> cut;
      for (int i : chosen)
        if (!domain.isCrease(i)) cut.push_back(i);
      std::sort(cut.begin(), cut.end());
      ClusterParams one = cfg.cluster;
      one.min_points = 1;
      const auto pieces = euclideanClusters(cloud, cut, one);
      if (!pieces.empty() && int(pieces[0].size()) >= cfg.target.min_points) chosen = pieces[0];
    }
    if (cloud.organized()) {
      const std::vector<int> parts = occludedParts(cloud, res.candidates, pick.value(), cfg.target.min_points);
      for (int k : parts) chosen.insert(chosen.end(), res.candidates[std::size_t(k)].begin(), res.candidates[std::size_t(k)].end());
      if (!parts.empty())
        res.selection_reason += "; joined " + std::to_string(parts.size()) + " part(s) of the colour seen beyond an occluder";
    }
    const double neighbour = cloud.organized() || !cfg.voxel.enabled ? 0.0 : 1.5 * cfg.voxel.leaf_size_m;
    chosen = growTarget(cloud, chosen, domain, res.hsv, cfg.grow, neighbour);
  }
  lap("grow");
  res.target = estimateTarget(cloud, chosen, res.plane, cfg.center);
  lap("center");
  res.total_ms = total.elapsedMs();
  return res;
}

}  // namespace naograsp::perception
