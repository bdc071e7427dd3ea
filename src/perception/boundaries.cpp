// The organized cloud's object boundaries for the target growth: the bottom band and the concave-crease
// test (a second difference along four directions, our cheap stand-in for PCL's OrganizedEdgeDetection with
// integral-image normals), computed by tiles where the growth looks.
#include "perception/boundaries.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "perception/pixel_rect.hpp"

namespace naograsp::perception {

using detail::boundingRect;
using Rect = detail::PixelRect;

namespace {

// One row of the valley measure (see GrowDomain::Boundaries::creaseTile): c the pixels' 3x3 means, a and b
// those of their neighbours at -+baseline; v* validities (1/0). Straight-line code over restrict rows, so
// that the compiler vectorises it (this file is compiled with -fno-trapping-math for the selects).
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

void GrowDomain::Boundaries::init(const Cloud& c, const GrowParams& params) {
  cloud = &c, p = params;
  W = int(c.width), H = int(c.height);
  TW = (W + T - 1) / T, TH = (H + T - 1) / T;
  mean_done.assign(std::size_t(TW) * TH, 0);
  crease_done.assign(std::size_t(TW) * TH, 0);
  const std::size_t n = std::size_t(W) * H;
  mx.reset(new float[n]), my.reset(new float[n]), mz.reset(new float[n]), mv.reset(new float[n]);
  crease_px.reset(new std::uint8_t[n]);
}

void GrowDomain::Boundaries::meanTile(int tx, int ty) {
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

void GrowDomain::Boundaries::ensureMeans(int xa, int ya, int xb, int yb) {  // pixels [xa, xb) x [ya, yb), clipped
  xa = std::max(0, xa), ya = std::max(0, ya), xb = std::min(W, xb), yb = std::min(H, yb);
  for (int ty = ya / T; ty <= (yb - 1) / T; ++ty)
    for (int tx = xa / T; tx <= (xb - 1) / T; ++tx)
      if (!mean_done[std::size_t(ty) * TW + tx]) meanTile(tx, ty);
}

void GrowDomain::Boundaries::creaseTile(int tx, int ty) {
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

bool GrowDomain::isCrease(int i) const { return boundaries_ && boundaries_->crease(i); }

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
  auto c = std::make_shared<GrowDomain::Boundaries>();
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
  d.boundaries_ = c;
  return d;
}

}  // namespace naograsp::perception
