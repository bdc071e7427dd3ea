// The target's centre under a box or cylinder model, its oriented box and grasp point (center.hpp).
#include "naograsp/perception/center.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>

namespace naograsp::perception {

namespace {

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

const char* toString(CenterModel m) { return enumName(m); }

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
    t.center_model = CenterModel::kVisibleCentroid;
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
      t.center_model = CenterModel::kCylinder;
      char buf[160];
      std::snprintf(buf, sizeof buf, "front is an arc: radius %.1f mm (visible width %.1f mm), arc RMS %.1f mm vs "
                    "line RMS %.1f mm", 1000 * r, 1000 * width, 1000 * rms, 1000 * line_rms);
      t.center_reason = buf;
    } else {
      a_c = (a_hi - a_lo) < width ? a_lo + 0.5 * width : 0.5 * (a_lo + a_hi);
      b_c = 0.5 * (b_lo + b_hi);
      t.center_model = CenterModel::kBox;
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
                    "allowed 0..%.0f): shape unclear", toString(t.center_model), 1000 * (a_c - a_lo), 1000 * (far - a_lo));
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

}  // namespace naograsp::perception
