// The table plane: RANSAC on a subsample, least-squares refinement, and the band above it (plane.hpp).
#include "naograsp/perception/plane.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

namespace naograsp::perception {

namespace {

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


// The plane and, when `above_out` is given, the band of above_params in the same final pass.
Result<PlaneFit> fitPlaneWithBand(const Cloud& cloud, const std::vector<int>& idx, const PlaneParams& p, Rng& rng,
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

}  // namespace

Result<PlaneFit> fitPlane(const Cloud& cloud, const std::vector<int>& idx, const PlaneParams& p, Rng& rng) {
  return fitPlaneWithBand(cloud, idx, p, rng, nullptr, nullptr);
}

Result<PlaneAndAbove> fitPlaneAndAbove(const Cloud& cloud, const std::vector<int>& idx, const PlaneParams& p,
                                       const AboveParams& above, Rng& rng) {
  PlaneAndAbove out;
  auto fit = fitPlaneWithBand(cloud, idx, p, rng, &above, &out.above);
  if (!fit) return Result<PlaneAndAbove>::failure(fit.status(), fit.message());
  out.plane = std::move(fit.value());
  return out;
}

const char* toString(NormalToward n) { return enumName(n); }

NormalToward parseNormalToward(const std::string& text, const std::string& what) {
  return parseEnum<NormalToward>(text, what);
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

}  // namespace naograsp::perception
