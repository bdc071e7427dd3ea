// Target growth that respects geometry: colour growth over the unsaturated parts of the target that stops at
// depth discontinuities and concave creases (where one object meets another or the table). Organized clouds
// test concavity on the image (a second difference along four directions, our cheap stand-in for PCL's
// OrganizedEdgeDetection with integral-image normals); unorganized clouds test it on PCA normals of the
// link's ends, as LCCP does for supervoxel adjacency.
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>

#include "naograsp/perception/pipeline.hpp"
#include "perception/grid_index.hpp"
#include "perception/pixel_rect.hpp"

namespace naograsp::perception {

namespace {

float dist2(const Xyz& a, const Xyz& b) {
  const float dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  return dx * dx + dy * dy + dz * dz;
}

bool hueIn(int h, const HsvRange& r) { return r.h_lo <= r.h_hi ? (h >= r.h_lo && h <= r.h_hi) : (h >= r.h_lo || h <= r.h_hi); }

bool conflicts(const std::uint8_t* v, const HsvRange& r, const GrowParams& p) {
  return v[1] >= p.conflict_saturation && v[2] >= r.v_lo && !hueIn(v[0], r);
}

using detail::boundingRect;
using Rect = detail::PixelRect;

using Grid = detail::GridIndex;

std::vector<int> growUnorganized(const Cloud& cloud, const std::vector<int>& seed, const std::vector<int>& allowed,
                                 const HsvRange& range, const GrowParams& p, const std::vector<std::uint8_t>& hsv,
                                 double neighbour_m) {
  const double r = std::max(p.tolerance_m, neighbour_m);
  const double r2 = r * r;
  const Grid grid(cloud, allowed, r);
  // Slot of each allowed point; normals from the covariance of the neighbours within 2r (a wider support
  // than the link length keeps them calm on voxelised data).
  std::vector<int> slot(cloud.size(), -1);
  for (std::size_t k = 0; k < allowed.size(); ++k) slot[std::size_t(allowed[k])] = int(k);
  const Grid wide(cloud, allowed, 2 * r);
  std::vector<Eigen::Vector3f> normal(allowed.size(), Eigen::Vector3f::Zero());
  for (std::size_t k = 0; k < allowed.size(); ++k) {
    const Xyz& q = cloud.xyz[std::size_t(allowed[k])];
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
    int n = 0;
    wide.forNeighbours(q, [&](int j) {
      const Xyz& b = cloud.xyz[std::size_t(j)];
      const Eigen::Vector3d v(b.x - q.x, b.y - q.y, b.z - q.z);
      if (v.squaredNorm() > 4 * r2) return;
      m += v, S += v * v.transpose(), ++n;
    });
    if (n < 5) continue;
    m /= n;
    const Eigen::Matrix3d C = S / n - m * m.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
    Eigen::Vector3f nn = es.eigenvectors().col(0).cast<float>();
    if (nn.dot(Eigen::Vector3f(q.x, q.y, q.z)) > 0) nn = -nn;  // toward the sensor at the origin
    normal[k] = nn;
  }
  std::vector<std::uint8_t> state(allowed.size(), 0);  // 0 may join, 1 blocked (colour), 2 in target
  for (std::size_t k = 0; k < allowed.size(); ++k)
    if (conflicts(&hsv[3 * k], range, p)) state[k] = 1;
  std::vector<int> stack;
  for (int i : seed) {
    const int k = slot[std::size_t(i)];
    if (k < 0) continue;
    if (state[std::size_t(k)] != 2) state[std::size_t(k)] = 2, stack.push_back(k);
  }
  const float cut = float(p.concave_ratio) * 1.5f;  // two normals, each tilting by about the ratio
  while (!stack.empty()) {
    const int k = stack.back();
    stack.pop_back();
    const Xyz& a = cloud.xyz[std::size_t(allowed[std::size_t(k)])];
    grid.forNeighbours(a, [&](int j) {
      const int m = slot[std::size_t(j)];
      if (m < 0 || state[std::size_t(m)] != 0) return;
      const Xyz& b = cloud.xyz[std::size_t(j)];
      const Eigen::Vector3f d(b.x - a.x, b.y - a.y, b.z - a.z);
      const float len2 = d.squaredNorm();
      if (len2 > float(r2)) return;
      // Concave link: the normals face each other along it (n_a . d > 0 > n_b . d).
      if (len2 > 0) {
        const Eigen::Vector3f u = d / std::sqrt(len2);
        if (normal[std::size_t(k)].dot(u) - normal[std::size_t(m)].dot(u) > cut) return;
      }
      state[std::size_t(m)] = 2;
      stack.push_back(m);
    });
  }
  std::vector<int> out;
  for (std::size_t k = 0; k < allowed.size(); ++k)
    if (state[k] == 2) out.push_back(allowed[k]);
  for (int i : seed)
    if (slot[std::size_t(i)] < 0) out.push_back(i);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace

// The lazy boundary test of an organized cloud: 3x3 means of finite pixels and the thinned valley measure,
// each computed on first use.
struct GrowDomain::Cache {
  const Cloud* cloud = nullptr;
  GrowParams p;
  int W = 0, H = 0;
  bool band = false;                    // the bottom band below the above points is allowed
  float nx = 0, ny = 0, nz = 0, d = 0, lo = 0, hi = 0;  // band: lo < height < hi
  int rx0 = 0, ry0 = 0, rx1 = 0, ry1 = 0;                // band only inside the above points' rectangle
  std::vector<std::uint8_t> mean_state;  // 0 unknown, 1 valid, 2 invalid
  std::unique_ptr<float[]> mean;         // 3 floats per pixel, written when first needed
  std::vector<std::uint8_t> thin;        // 0 unknown, 1 no, 2 crease (thinned)

  bool meanAt(int x, int y, float* out) {
    if (x < 0 || y < 0 || x >= W || y >= H) return false;
    const std::size_t i = std::size_t(y) * W + x;
    if (mean_state[i] == 0) {
      float ax = 0, ay = 0, az = 0;
      int c = 0;
      for (int yy = std::max(0, y - 1); yy <= std::min(H - 1, y + 1); ++yy)
        for (int xx = std::max(0, x - 1); xx <= std::min(W - 1, x + 1); ++xx) {
          const Xyz& q = cloud->xyz[std::size_t(yy) * W + xx];
          if (!q.finite()) continue;
          ax += q.x, ay += q.y, az += q.z, ++c;
        }
      if (c >= 5) {
        mean[3 * i] = ax / c, mean[3 * i + 1] = ay / c, mean[3 * i + 2] = az / c;
        mean_state[i] = 1;
      } else {
        mean_state[i] = 2;
      }
    }
    if (mean_state[i] != 1) return false;
    out[0] = mean[3 * i], out[1] = mean[3 * i + 1], out[2] = mean[3 * i + 2];
    return true;
  }
  // How far the surface at (x, y) lies behind the chord of its neighbours at +-s along direction dk, along
  // the viewing ray, as a fraction of the chord length, squared (0 when unknown or in front).
  float valley(int x, int y, int dk) {
    static const int dirs[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};
    const int s = p.baseline_px;
    float c[3], a[3], b[3];
    if (!meanAt(x, y, c) || !meanAt(x - s * dirs[dk][0], y - s * dirs[dk][1], a) ||
        !meanAt(x + s * dirs[dk][0], y + s * dirs[dk][1], b))
      return 0.0f;
    // Squared throughout (no square roots): the caller compares squared ratios, which orders them alike.
    const float mx = 0.5f * (a[0] + b[0]) - c[0], my = 0.5f * (a[1] + b[1]) - c[1], mz = 0.5f * (a[2] + b[2]) - c[2];
    const float behind = -(mx * c[0] + my * c[1] + mz * c[2]);  // times |c|
    if (behind <= 0) return 0.0f;
    const float ex = b[0] - a[0], ey = b[1] - a[1], ez = b[2] - a[2];
    const float chord2 = (ex * ex + ey * ey + ez * ez) * (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);  // times |c|^2
    // A crease joins two continuous surfaces: both half-chords of similar length. At an occluding edge one
    // half jumps to the occluder (its length is the depth gap): a discontinuity, not a crease.
    const float la2 = (a[0] - c[0]) * (a[0] - c[0]) + (a[1] - c[1]) * (a[1] - c[1]) + (a[2] - c[2]) * (a[2] - c[2]);
    const float lb2 = (b[0] - c[0]) * (b[0] - c[0]) + (b[1] - c[1]) * (b[1] - c[1]) + (b[2] - c[2]) * (b[2] - c[2]);
    if (la2 > 9.0f * lb2 || lb2 > 9.0f * la2) return 0.0f;
    return chord2 > 0 ? behind * behind / chord2 : 0.0f;
  }
  bool thinAt(int x, int y) {
    if (x < 0 || y < 0 || x >= W || y >= H) return false;
    const std::size_t i = std::size_t(y) * W + x;
    if (thin[i] == 0) {
      static const int dirs[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};
      thin[i] = 1;
      const float ratio = float(p.concave_ratio * p.concave_ratio);  // valley() returns squared ratios
      for (int dk = 0; dk < 4; ++dk) {
        const float v = valley(x, y, dk);
        if (v <= ratio) continue;
        // Non-maximum suppression along the direction: only the bottom of the valley is the crease.
        if (v < valley(x - dirs[dk][0], y - dirs[dk][1], dk) || v < valley(x + dirs[dk][0], y + dirs[dk][1], dk)) continue;
        thin[i] = 2;
        break;
      }
    }
    return thin[i] == 2;
  }
  // Dilated by one pixel, so that the thinned line has no diagonal gaps.
  bool crease(int i) {
    const int x = i % W, y = i / W;
    for (int yy = y - 1; yy <= y + 1; ++yy)
      for (int xx = x - 1; xx <= x + 1; ++xx)
        if (thinAt(xx, yy)) return true;
    return false;
  }
  // In the domain: an above point, or a finite pixel of the bottom band.
  bool inBand(int i) const {
    if (!band) return false;
    const int x = i % W, y = i / W;
    if (x < rx0 || x >= rx1 || y < ry0 || y >= ry1) return false;
    const Xyz& q = cloud->xyz[std::size_t(i)];
    if (!q.finite()) return false;
    const float h = nx * q.x + ny * q.y + nz * q.z + d;
    return h > lo && h < hi;
  }
};

bool GrowDomain::isCrease(int i) const { return cache && cache->crease(i); }

namespace {
// HSV of one packed colour in OpenCV's 8-bit convention (H 0..179, S and V 0..255), for the bottom band's
// pixels (the above points use OpenCV's own conversion; this one may differ from it by one unit).
void hsvOfPixel(std::uint32_t c, std::uint8_t out[3]) {
  const int r = red(c), g = green(c), b = blue(c);
  const int v = std::max({r, g, b}), mn = std::min({r, g, b}), diff = v - mn;
  const int sat = v ? (diff * 255 + v / 2) / v : 0;
  double h = 0;
  if (diff) {
    if (v == r) h = 60.0 * (g - b) / diff;
    else if (v == g) h = 120.0 + 60.0 * (b - r) / diff;
    else h = 240.0 + 60.0 * (r - g) / diff;
    if (h < 0) h += 360.0;
  }
  out[0] = std::uint8_t(int(std::lround(h / 2.0)) % 180);
  out[1] = std::uint8_t(sat);
  out[2] = std::uint8_t(v);
}
}  // namespace

std::vector<std::uint8_t> concaveCreases(const Cloud& cloud, const std::vector<int>& idx, const GrowParams& p) {
  std::vector<std::uint8_t> crease(cloud.size(), 0);
  if (!cloud.organized() || idx.empty()) return crease;
  const GrowDomain d = buildGrowDomain(cloud, {}, {}, nullptr, p);
  for (int i : idx) crease[std::size_t(i)] = d.isCrease(i) ? 1 : 0;
  return crease;
}

GrowDomain buildGrowDomain(const Cloud& cloud, const std::vector<int>& above, const std::vector<std::uint8_t>& hsv_above,
                           const PlaneFit* plane, const GrowParams& p) {
  GrowDomain d;
  d.idx = above;
  d.hsv = hsv_above;
  if (!cloud.organized()) return d;
  auto c = std::make_shared<GrowDomain::Cache>();
  c->cloud = &cloud;
  c->p = p;
  c->W = int(cloud.width), c->H = int(cloud.height);
  c->mean_state.assign(cloud.size(), 0);
  c->mean.reset(new float[3 * cloud.size()]);
  c->thin.assign(cloud.size(), 0);
  if (plane && !above.empty()) {
    c->nx = float(plane->normal.x()), c->ny = float(plane->normal.y()), c->nz = float(plane->normal.z());
    c->d = float(plane->d);
    float lowest = std::numeric_limits<float>::infinity();
    for (int i : above) {
      const Xyz& q = cloud.xyz[std::size_t(i)];
      lowest = std::min(lowest, c->nx * q.x + c->ny * q.y + c->nz * q.z + c->d);
    }
    const Rect r = boundingRect(cloud, above, 2);
    c->rx0 = r.x0, c->ry0 = r.y0, c->rx1 = r.x1, c->ry1 = r.y1;
    c->lo = float(p.min_height_m), c->hi = lowest;
    c->band = c->hi > c->lo;
  }
  d.cache = c;
  return d;
}

std::vector<int> growTarget(const Cloud& cloud, const std::vector<int>& seed, const std::vector<int>& allowed,
                            const HsvRange& range, const GrowParams& p, const std::vector<std::uint8_t>* pre,
                            const PlaneFit* plane, double neighbour_m) {
  if (!p.enabled || !cloud.hasColor() || seed.empty()) return seed;
  const std::vector<std::uint8_t> own = pre ? std::vector<std::uint8_t>() : hsvOfPoints(cloud, allowed);
  return growTarget(cloud, seed, buildGrowDomain(cloud, allowed, pre ? *pre : own, plane, p), range, p, neighbour_m);
}

std::vector<int> growTarget(const Cloud& cloud, const std::vector<int>& seed, const GrowDomain& domain,
                            const HsvRange& range, const GrowParams& p, double neighbour_m) {
  if (!p.enabled || !cloud.hasColor() || seed.empty()) return seed;
  if (!cloud.organized()) return growUnorganized(cloud, seed, domain.idx, range, p, domain.hsv, neighbour_m);
  const int W = int(cloud.width), H = int(cloud.height), w = p.window_px;
  GrowDomain::Cache* cache = domain.cache.get();
  // 0: not in the domain, 1: may join, 2: in the target, 3: crease pixel, 4: another colour, 5: another
  // colour, visited and left out, 6: not yet classified (a domain pixel whose crease test has not run: the growth classifies pixels as it meets them).
  std::vector<std::uint8_t> state(cloud.size(), 0);
  for (std::size_t k = 0; k < domain.idx.size(); ++k)
    state[std::size_t(domain.idx[k])] = conflicts(&domain.hsv[3 * k], range, p) ? 4 : 6;
  auto classify = [&](int j) {
    std::uint8_t& st = state[std::size_t(j)];
    if (st == 0 && cache && cache->inBand(j)) {
      std::uint8_t v[3];
      hsvOfPixel(cloud.rgba[std::size_t(j)], v);
      st = conflicts(v, range, p) ? 4 : 6;
    }
    if (st == 6) st = cache && cache->crease(j) ? 3 : 1;
  };
  const float tol2 = float(p.tolerance_m * p.tolerance_m);
  std::vector<int> stack, grown;
  for (int i : seed) {
    if (state[std::size_t(i)] == 2) continue;
    state[std::size_t(i)] = 2;
    stack.push_back(i);
  }
  auto near = [&](int i, int j) {
    const Xyz& a = cloud.xyz[std::size_t(i)];
    const Xyz& b = cloud.xyz[std::size_t(j)];
    const float dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
    return dx * dx + dy * dy + dz * dz <= tol2;
  };
  // One pass over each grown pixel's window: it classifies the pixels it meets, grows into those that may
  // join, and notes the crease pixels (kCrease) and other-colour pixels within one pixel (kOther) that it
  // touches, for the two steps after the growth (which would otherwise scan every window again).
  std::vector<int> crease_touched, other_touched;
  auto spread = [&](int i, std::vector<int>* next) {
    const int x = i % W, y = i / W;
    for (int yy = std::max(0, y - w); yy <= std::min(H - 1, y + w); ++yy)
      for (int xx = std::max(0, x - w); xx <= std::min(W - 1, x + w); ++xx) {
        const int j = yy * W + xx;
        std::uint8_t st = state[std::size_t(j)];
        if (st == 2 || !near(i, j)) continue;
        if (st == 0 || st == 6) classify(j), st = state[std::size_t(j)];
        if (st == 1) {
          state[std::size_t(j)] = 2;
          next->push_back(j);
        } else if (st == 3) {
          crease_touched.push_back(j);
        } else if (st == 4 && std::abs(xx - x) <= 1 && std::abs(yy - y) <= 1) {
          other_touched.push_back(j);
        }
      }
  };
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    grown.push_back(i);
    spread(i, &stack);
  }
  // The crease pixels next to the target belong to one side or the other: take those it touches (one step,
  // so the crease still separates the two sides).
  const std::size_t n_main = grown.size();
  for (int j : crease_touched)
    if (state[std::size_t(j)] == 3) state[std::size_t(j)] = 2, grown.push_back(j);
  // Print of another colour at the target's edge (a picture on its side): a connected region of such
  // pixels reached from the target without crossing a crease joins when it is small beside the target
  // (at most a quarter); a neighbouring object of another colour is as large as an object. The starts are
  // the other-colour pixels next to the target: those the growth noted, and those next to the crease
  // pixels just taken. A visited pixel that stays out is marked 5.
  {
    for (std::size_t g = w >= 1 ? n_main : 0; g < grown.size(); ++g) {
      const int i = grown[g], x = i % W, y = i / W;
      for (int yy = std::max(0, y - 1); yy <= std::min(H - 1, y + 1); ++yy)
        for (int xx = std::max(0, x - 1); xx <= std::min(W - 1, x + 1); ++xx) {
          const int j = yy * W + xx;
          if (state[std::size_t(j)] == 4 && near(i, j)) other_touched.push_back(j);
        }
    }
    std::vector<int> comp, st;
    const std::size_t n0 = grown.size();
    for (int j0 : other_touched) {
      if (state[std::size_t(j0)] != 4) continue;
      comp.clear();
      st.assign(1, j0);
      state[std::size_t(j0)] = 5;
      while (!st.empty()) {
        const int q = st.back();
        st.pop_back();
        comp.push_back(q);
        const int qx = q % W, qy = q / W;
        for (int y2 = std::max(0, qy - 1); y2 <= std::min(H - 1, qy + 1); ++y2)
          for (int x2 = std::max(0, qx - 1); x2 <= std::min(W - 1, qx + 1); ++x2) {
            const int r2 = y2 * W + x2;
            if (state[std::size_t(r2)] != 4 || !near(q, r2)) continue;
            state[std::size_t(r2)] = 5;
            st.push_back(r2);
          }
      }
      if (4 * comp.size() <= n0)
        for (int q : comp) state[std::size_t(q)] = 2, grown.push_back(q);
    }
  }
  // Holes: regions not in the target that it encloses (print of another colour, specular spots, crease
  // specks on a face). A 4-connected region of the target's rectangle that does not reach the rectangle's
  // edge joins, as far as its pixels are in the domain and at the range of the target around them (a hole
  // through which the background shows stays out). A neighbouring object is never enclosed.
  if (!grown.empty()) {
    int x0 = W, y0 = H, x1 = -1, y1 = -1;
    for (int i : grown) x0 = std::min(x0, i % W), x1 = std::max(x1, i % W), y0 = std::min(y0, i / W), y1 = std::max(y1, i / W);
    const int rw = x1 - x0 + 1, rh = y1 - y0 + 1;
    std::vector<int> comp(std::size_t(rw) * std::size_t(rh), -1);  // -1 unvisited, -2 target
    for (int i : grown) comp[std::size_t(i / W - y0) * rw + std::size_t(i % W - x0)] = -2;
    std::vector<int> stack2, members;
    for (int start = 0; start < rw * rh; ++start) {
      if (comp[std::size_t(start)] != -1) continue;
      members.clear();
      bool open = false;
      double ring_sum = 0, hole_sum = 0;
      int ring_n = 0, hole_n = 0;
      comp[std::size_t(start)] = start;
      stack2.assign(1, start);
      while (!stack2.empty()) {
        const int q = stack2.back();
        stack2.pop_back();
        members.push_back(q);
        const int qx = q % rw, qy = q / rw;
        if (qx == 0 || qy == 0 || qx == rw - 1 || qy == rh - 1) open = true;
        const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
        for (const auto& d : nb) {
          const int nx = qx + d[0], ny = qy + d[1];
          if (nx < 0 || ny < 0 || nx >= rw || ny >= rh) continue;
          const int o = ny * rw + nx;
          if (comp[std::size_t(o)] == -2) {
            const Xyz& t = cloud.xyz[std::size_t((y0 + ny) * W + x0 + nx)];
            ring_sum += std::sqrt(double(t.x) * t.x + double(t.y) * t.y + double(t.z) * t.z), ++ring_n;
          } else if (comp[std::size_t(o)] == -1) {
            comp[std::size_t(o)] = start;
            stack2.push_back(o);
          }
        }
      }
      if (open || members.size() > grown.size() / 4) continue;
      for (int q : members) {
        const std::size_t i = std::size_t((y0 + q / rw) * W + x0 + q % rw);
        if (state[i] == 0) continue;
        const Xyz& t = cloud.xyz[i];
        hole_sum += std::sqrt(double(t.x) * t.x + double(t.y) * t.y + double(t.z) * t.z), ++hole_n;
      }
      if (hole_n == 0 || ring_n == 0 || std::abs(hole_sum / hole_n - ring_sum / ring_n) > 2 * p.tolerance_m) continue;
      for (int q : members) {
        const int i = (y0 + q / rw) * W + x0 + q % rw;
        if (state[std::size_t(i)] == 0) continue;
        state[std::size_t(i)] = 2;
        grown.push_back(i);
      }
    }
  }
  // Sorted output by scanning the target's rows (cheaper than sorting a compact region's indices).
  int lo = int(cloud.size()), hi = -1;
  for (int i : grown) lo = std::min(lo, i), hi = std::max(hi, i);
  std::vector<int> out;
  out.reserve(grown.size());
  for (int i = lo; i <= hi; ++i)
    if (state[std::size_t(i)] == 2) out.push_back(i);
  return out;
}

std::vector<int> occludedParts(const Cloud& cloud, const std::vector<std::vector<int>>& candidates, int target,
                               int min_points) {
  std::vector<int> out;
  if (!cloud.organized() || target < 0 || target >= int(candidates.size())) return out;
  const int W = int(cloud.width);
  auto sample = [&](const std::vector<int>& c) {
    std::vector<int> s;
    const std::size_t step = std::max<std::size_t>(1, c.size() / 150);  // the nearest pair need not be exact
    for (std::size_t k = 0; k < c.size(); k += step) s.push_back(c[k]);
    return s;
  };
  const std::vector<int> ts = sample(candidates[std::size_t(target)]);
  for (int k = 0; k < int(candidates.size()); ++k) {
    if (k == target || int(candidates[std::size_t(k)].size()) < min_points) continue;
    const std::vector<int> cs = sample(candidates[std::size_t(k)]);
    // Nearest pixel pair in the image.
    int bi = -1, bj = -1;
    long best = std::numeric_limits<long>::max();
    for (int i : ts)
      for (int j : cs) {
        const long dx = i % W - j % W, dy = i / W - j / W, d = dx * dx + dy * dy;
        if (d < best) best = d, bi = i, bj = j;
      }
    if (bi < 0) continue;
    const Xyz& a = cloud.xyz[std::size_t(bi)];
    const Xyz& b = cloud.xyz[std::size_t(bj)];
    const double gap = std::sqrt(double(dist2(a, b)));
    const double da = std::sqrt(double(a.x) * a.x + double(a.y) * a.y + double(a.z) * a.z);
    const double db = std::sqrt(double(b.x) * b.x + double(b.y) * b.y + double(b.z) * b.z);
    if (gap > 0.3 || std::abs(da - db) > 0.03 + 0.15 * gap) continue;
    // Walk the segment. Between the two parts there must be something in front: a jump nearer by >= 2 cm
    // leaving the target, a jump back by >= 2 cm reaching the part, and only nearer pixels in between. (A
    // part on the occluder itself -- a touching object nearer the sensor -- has no jump back.)
    const int x0 = bi % W, y0 = bi / W, x1 = bj % W, y1 = bj / W;
    const int steps = std::max(std::abs(x1 - x0), std::abs(y1 - y0));
    if (steps < 2) continue;
    std::vector<double> rng{da}, line{da};
    for (int t = 1; t < steps; ++t) {
      const double f = double(t) / steps;
      const int x = int(std::lround(x0 + f * (x1 - x0))), y = int(std::lround(y0 + f * (y1 - y0)));
      const Xyz& q = cloud.xyz[std::size_t(y * W + x)];
      if (!q.finite()) continue;
      rng.push_back(std::sqrt(double(q.x) * q.x + double(q.y) * q.y + double(q.z) * q.z));
      line.push_back(da + f * (db - da));
    }
    rng.push_back(db), line.push_back(db);
    int in = -1, back = -1;
    for (std::size_t m = 1; m < rng.size(); ++m) {
      if (in < 0 && rng[m] < rng[m - 1] - 0.02) in = int(m);
      if (rng[m] > rng[m - 1] + 0.02) back = int(m);
    }
    if (in < 0 || back <= in) continue;
    int nearer = 0;
    for (int m = in; m < back; ++m) nearer += rng[std::size_t(m)] < line[std::size_t(m)] - 0.02 ? 1 : 0;
    const int span = back - in;
    if (nearer >= span - std::max(1, span / 10)) out.push_back(k);
  }
  return out;
}

}  // namespace naograsp::perception
