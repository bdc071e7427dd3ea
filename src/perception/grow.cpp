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

bool conflicts(const std::uint8_t* v, const HsvRange& r, const GrowParams& p) {
  // & rather than &&: three cheap tests, no short-circuit branches (the loops over every above point).
  const int h = v[0];
  const bool in = r.h_lo <= r.h_hi ? ((h >= r.h_lo) & (h <= r.h_hi)) : ((h >= r.h_lo) | (h <= r.h_hi));
  return (v[1] >= p.conflict_saturation) & (v[2] >= r.v_lo) & !in;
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

// One row of the valley measure (see GrowDomain::Cache::creaseTile): c the pixels' 3x3 means, a and b
// those of their neighbours at -+baseline; v* validities (1/0). Straight-line code over restrict rows, so
// that the compiler vectorises it (grow.cpp is compiled with -fno-trapping-math for the selects).
void valleyRow(const float* __restrict cxp, const float* __restrict cyp, const float* __restrict czp,
               const float* __restrict cvp, const float* __restrict axp, const float* __restrict ayp,
               const float* __restrict azp, const float* __restrict avp, const float* __restrict bxp,
               const float* __restrict byp, const float* __restrict bzp, const float* __restrict bvp,
               float* __restrict out, int n) {
  for (int x = 0; x < n; ++x) {
    const float cx = cxp[x], cy = cyp[x], cz = czp[x];
    const float ax = axp[x], ay = ayp[x], az = azp[x], bx = bxp[x], by = byp[x], bz = bzp[x];
    const float mxv = 0.5f * (ax + bx) - cx, myv = 0.5f * (ay + by) - cy, mzv = 0.5f * (az + bz) - cz;
    const float behind = -(mxv * cx + myv * cy + mzv * cz);  // times |c|
    const float ex = bx - ax, ey = by - ay, ez = bz - az;
    const float chord2 = (ex * ex + ey * ey + ez * ez) * (cx * cx + cy * cy + cz * cz);  // times |c|^2
    // A crease joins two continuous surfaces: both half-chords of similar length. At an occluding edge one
    // half jumps to the occluder (its length is the depth gap): a discontinuity, not a crease.
    const float la2 = (ax - cx) * (ax - cx) + (ay - cy) * (ay - cy) + (az - cz) * (az - cz);
    const float lb2 = (bx - cx) * (bx - cx) + (by - cy) * (by - cy) + (bz - cz) * (bz - cz);
    const bool ok = (cvp[x] * avp[x] * bvp[x] > 0.0f) & (behind > 0.0f) & (chord2 > 0.0f) & (la2 <= 9.0f * lb2) &
                    (lb2 <= 9.0f * la2);
    const float v = behind * behind / (chord2 > 0.0f ? chord2 : 1.0f);
    out[x] = ok ? v : 0.0f;
  }
}

// One row of 3x3 means: r0..r2 the rows above, at and below (each n + 2 long, 0 where no finite pixel), for
// each of x, y, z and the count; the sums in the neighbourhood's raster order, so bit for bit those of the
// finite pixels alone. Valid with at least 5 finite pixels.
void meanRow(const float* const* __restrict rows, float* __restrict mxo, float* __restrict myo,
             float* __restrict mzo, float* __restrict mvo, int n) {
  const float *x0 = rows[0], *x1 = rows[1], *x2 = rows[2], *y0 = rows[3], *y1 = rows[4], *y2 = rows[5];
  const float *z0 = rows[6], *z1 = rows[7], *z2 = rows[8], *n0 = rows[9], *n1 = rows[10], *n2 = rows[11];
  for (int q = 0; q < n; ++q) {
    const float ax = x0[q] + x0[q + 1] + x0[q + 2] + x1[q] + x1[q + 1] + x1[q + 2] + x2[q] + x2[q + 1] + x2[q + 2];
    const float ay = y0[q] + y0[q + 1] + y0[q + 2] + y1[q] + y1[q + 1] + y1[q + 2] + y2[q] + y2[q + 1] + y2[q + 2];
    const float az = z0[q] + z0[q + 1] + z0[q + 2] + z1[q] + z1[q + 1] + z1[q + 2] + z2[q] + z2[q + 1] + z2[q + 2];
    const float an = n0[q] + n0[q + 1] + n0[q + 2] + n1[q] + n1[q + 1] + n1[q + 2] + n2[q] + n2[q + 1] + n2[q + 2];
    const bool ok = an >= 5.0f;
    const float c = an > 1.0f ? an : 1.0f;  // the count (exact in float) where it matters
    const float kx = ax / c;
    const float ky = ay / c;
    const float kz = az / c;
    mxo[q] = ok ? kx : 0.0f;
    myo[q] = ok ? ky : 0.0f;
    mzo[q] = ok ? kz : 0.0f;
    mvo[q] = ok ? 1.0f : 0.0f;
  }
}

}  // namespace

// The boundary test of an organized cloud, computed by 16 x 16 tiles on first use: 3x3 means of finite
// pixels, the valley measure in four directions, its non-maximum suppression and the one-pixel dilation. A
// tile is computed densely in straight loops over rows of planes (the compiler vectorises them), which is
// several times cheaper than testing pixel by pixel; a tile costs about as much as 2-3 pixel tests did per
// pixel, and the growth asks for the tiles around the target only.
struct GrowDomain::Cache {
  static constexpr int T = 16;          // tile side (pixels)
  const Cloud* cloud = nullptr;
  GrowParams p;
  int W = 0, H = 0, TW = 0, TH = 0;      // image and tile-grid sizes
  bool band = false;                    // the bottom band below the above points is allowed
  float nx = 0, ny = 0, nz = 0, d = 0, lo = 0, hi = 0;  // band: lo < height < hi
  int rx0 = 0, ry0 = 0, rx1 = 0, ry1 = 0;                // band only inside the above points' rectangle
  std::vector<std::uint8_t> mean_done, crease_done;     // per tile
  std::unique_ptr<float[]> mx, my, mz, mv;              // per pixel: 3x3 mean and validity (1/0), by tiles
  std::unique_ptr<std::uint8_t[]> crease_px;            // per pixel: 1 on a (dilated) crease, by tiles

  void init(const Cloud& c, const GrowParams& params) {
    cloud = &c, p = params;
    W = int(c.width), H = int(c.height);
    TW = (W + T - 1) / T, TH = (H + T - 1) / T;
    mean_done.assign(std::size_t(TW) * TH, 0);
    crease_done.assign(std::size_t(TW) * TH, 0);
    const std::size_t n = std::size_t(W) * H;
    mx.reset(new float[n]), my.reset(new float[n]), mz.reset(new float[n]), mv.reset(new float[n]);
    crease_px.reset(new std::uint8_t[n]);
  }

  // Means of the finite pixels of each pixel's 3x3 neighbourhood (valid with at least 5), for one tile.
  // Summed in raster order of the neighbourhood with 0 for missing pixels, so the sums are those of the
  // finite pixels alone, bit for bit.
  void meanTile(int tx, int ty) {
    constexpr int B = T + 2;
    float cx[B][B], cy[B][B], cz[B][B], cn[B][B];
    const int x0 = tx * T, y0 = ty * T, x1 = std::min(W, x0 + T), y1 = std::min(H, y0 + T);
    const int qa = std::max(0, x0 - 1) - (x0 - 1), qb = std::min(W, x0 - 1 + B) - (x0 - 1);  // in the image
    for (int r = 0; r < B; ++r) {
      std::fill(cx[r], cx[r] + B, 0.0f), std::fill(cy[r], cy[r] + B, 0.0f);
      std::fill(cz[r], cz[r] + B, 0.0f), std::fill(cn[r], cn[r] + B, 0.0f);
      const int y = y0 - 1 + r;
      if (y < 0 || y >= H) continue;
      const Xyz* row = &cloud->xyz[std::size_t(y) * W + std::size_t(x0 - 1 + qa)] - qa;
      for (int q = qa; q < qb; ++q) {
        const Xyz v = row[q];
        const bool ok = std::isfinite(v.x) & std::isfinite(v.y) & std::isfinite(v.z);
        cx[r][q] = ok ? v.x : 0.0f, cy[r][q] = ok ? v.y : 0.0f, cz[r][q] = ok ? v.z : 0.0f;
        cn[r][q] = ok ? 1.0f : 0.0f;
      }
    }
    for (int y = y0; y < y1; ++y) {
      const int r = y - y0 + 1;
      const std::size_t at = std::size_t(y) * W + x0;
      const float* rows[12] = {cx[r - 1], cx[r], cx[r + 1], cy[r - 1], cy[r], cy[r + 1],
                               cz[r - 1], cz[r], cz[r + 1], cn[r - 1], cn[r], cn[r + 1]};
      meanRow(rows, &mx[at], &my[at], &mz[at], &mv[at], x1 - x0);
    }
    mean_done[std::size_t(ty) * TW + tx] = 1;
  }
  void ensureMeans(int xa, int ya, int xb, int yb) {  // pixels [xa, xb) x [ya, yb), clipped
    xa = std::max(0, xa), ya = std::max(0, ya), xb = std::min(W, xb), yb = std::min(H, yb);
    for (int ty = ya / T; ty <= (yb - 1) / T; ++ty)
      for (int tx = xa / T; tx <= (xb - 1) / T; ++tx)
        if (!mean_done[std::size_t(ty) * TW + tx]) meanTile(tx, ty);
  }

  // The crease test of one tile. valley: how far the surface at a pixel (of 3x3 mean c) lies behind the
  // chord of its neighbours a, b at +-baseline_px along a direction, along the viewing ray, as a squared
  // fraction of the chord length (0 when unknown or in front; squared throughout, which orders alike). A
  // crease pixel has a valley above concave_ratio^2 that is a maximum along its direction (thinning); the
  // crease is then dilated by one pixel, so the thinned line has no diagonal gaps.
  void creaseTile(int tx, int ty) {
    static const int dirs[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};
    constexpr int M = 2, B = T + 2 * M;  // valleys on the tile +-2 (thinning on +-1, dilation on the tile)
    const int s = p.baseline_px;
    const int x0 = tx * T, y0 = ty * T, x1 = std::min(W, x0 + T), y1 = std::min(H, y0 + T);
    ensureMeans(x0 - M - s, y0 - M - s, x1 + M + s, y1 + M + s);
    float V[4][B][B];
    const float ratio = float(p.concave_ratio * p.concave_ratio);
    for (int dk = 0; dk < 4; ++dk) {
      const int dx = dirs[dk][0], dy = dirs[dk][1];
      // Pixels whose both neighbours lie in the image.
      const int vx0 = std::max(x0 - M, s * std::abs(dx)), vx1 = std::min(x1 + M, W - s * std::abs(dx));
      for (int r = 0; r < B; ++r) {
        float* out = V[dk][r];
        std::fill(out, out + B, 0.0f);
        const int y = y0 - M + r;
        if (y - s * std::abs(dy) < 0 || y + s * std::abs(dy) >= H || vx1 <= vx0) continue;
        const std::size_t rc = std::size_t(y) * W, ra = std::size_t(y - s * dy) * W, rb = std::size_t(y + s * dy) * W;
        const std::size_t ca = rc + vx0, aa = ra + vx0 - s * dx, ba = rb + vx0 + s * dx;
        valleyRow(&mx[ca], &my[ca], &mz[ca], &mv[ca], &mx[aa], &my[aa], &mz[aa], &mv[aa], &mx[ba], &my[ba], &mz[ba],
                  &mv[ba], out + (vx0 - (x0 - M)), vx1 - vx0);
      }
    }
    // Thinned crease on the tile +-1 (pixels outside the image have valley 0 and are no crease).
    constexpr int B1 = T + 2;
    std::uint8_t thin[B1][B1] = {};
    for (int r = 1; r < B - 1; ++r)
      for (int q = 1; q < B - 1; ++q) {
        bool on = false;
        for (int dk = 0; dk < 4; ++dk) {
          const float v = V[dk][r][q];
          const int dx = dirs[dk][0], dy = dirs[dk][1];
          on = on || (v > ratio && v >= V[dk][r - dy][q - dx] && v >= V[dk][r + dy][q + dx]);
        }
        thin[r - 1][q - 1] = on ? 1 : 0;
      }
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) {
        const int r = y - y0 + 1, q = x - x0 + 1;
        const int any = thin[r - 1][q - 1] | thin[r - 1][q] | thin[r - 1][q + 1] | thin[r][q - 1] | thin[r][q] |
                        thin[r][q + 1] | thin[r + 1][q - 1] | thin[r + 1][q] | thin[r + 1][q + 1];
        crease_px[std::size_t(y) * W + x] = std::uint8_t(any);
      }
    crease_done[std::size_t(ty) * TW + tx] = 1;
  }
  bool crease(int i) {
    const int x = i % W, y = i / W;
    const std::size_t t = std::size_t(y / T) * TW + x / T;
    if (!crease_done[t]) creaseTile(x / T, y / T);
    return crease_px[std::size_t(i)] != 0;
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
  c->init(cloud, p);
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
  // The target's rectangle, inclusive (the holes joined below lie inside it, so it also bounds the output scan).
  const Rect rect = boundingRect(cloud, grown, 0);
  const int x0 = rect.x0, y0 = rect.y0, x1 = rect.x1 - 1, y1 = rect.y1 - 1;
  if (!grown.empty()) {
    const int rw = x1 - x0 + 1, rh = y1 - y0 + 1;
    std::vector<int> comp(std::size_t(rw) * std::size_t(rh), -1);  // -1 unvisited, -2 target
    for (int i : grown) {
      const int y = i / W, x = i - y * W;
      comp[std::size_t(y - y0) * rw + std::size_t(x - x0)] = -2;
    }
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
  // Sorted output by scanning the target's rectangle, branch-free (cheaper than sorting a compact region's
  // indices, and than testing every pixel of its rows). Every target pixel is in `grown` once, so that is the
  // count, and all of them lie in the rectangle.
  std::vector<int> out;
  if (grown.empty()) return out;
  const std::size_t cap = grown.size();
  out.resize(cap + 1);  // one slot more: the branch-free loop writes one past the last target pixel
  int* o = out.data();
  std::size_t m = 0;
  const std::uint8_t* stp = state.data();
  for (int y = y0; y <= y1; ++y)
    for (int j = y * W + x0, e = y * W + x1; j <= e; ++j) {
      o[m] = j;
      m += (stp[j] == 2) & (m < cap) ? 1 : 0;  // never past the buffer, even if the count were wrong
    }
  out.resize(m);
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
  // Column and row of each sampled pixel, found once (not two divisions per pair).
  auto columnsRows = [&](const std::vector<int>& s, std::vector<long>& x, std::vector<long>& y) {
    x.resize(s.size()), y.resize(s.size());
    for (std::size_t k = 0; k < s.size(); ++k) x[k] = s[k] % W, y[k] = s[k] / W;
  };
  const std::vector<int> ts = sample(candidates[std::size_t(target)]);
  std::vector<long> tx, ty, cx, cy;
  columnsRows(ts, tx, ty);
  for (int k = 0; k < int(candidates.size()); ++k) {
    if (k == target || int(candidates[std::size_t(k)].size()) < min_points) continue;
    const std::vector<int> cs = sample(candidates[std::size_t(k)]);
    columnsRows(cs, cx, cy);
    // Nearest pixel pair in the image.
    int bi = -1, bj = -1;
    long best = std::numeric_limits<long>::max();
    for (std::size_t a = 0; a < ts.size(); ++a)
      for (std::size_t b = 0; b < cs.size(); ++b) {
        const long dx = tx[a] - cx[b], dy = ty[a] - cy[b], d = dx * dx + dy * dy;
        if (d < best) best = d, bi = ts[a], bj = cs[b];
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
