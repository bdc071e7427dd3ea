#pragma once
// The organized cloud's object boundaries for the target growth (private to the perception module): the
// bottom band and the concave-crease test, memoised by tiles. See boundaries.cpp.
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "naograsp/perception/grow.hpp"

namespace naograsp::perception {

// The boundary test of an organized cloud, computed by 16 x 16 tiles on first use: 3x3 means of finite
// pixels, the valley measure in four directions, its non-maximum suppression and the one-pixel dilation. A
// tile is computed densely in straight loops over rows of planes (the compiler vectorises them), which is
// several times cheaper than testing pixel by pixel; a tile costs about as much as 2-3 pixel tests did per
// pixel, and the growth asks for the tiles around the target only.
class GrowDomain::Boundaries {
 public:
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


  void init(const Cloud& c, const GrowParams& params);

  // Means of the finite pixels of each pixel's 3x3 neighbourhood (valid with at least 5), for one tile.
  // Summed in raster order of the neighbourhood with 0 for missing pixels, so the sums are those of the
  // finite pixels alone, bit for bit.
  void meanTile(int tx, int ty);
  void ensureMeans(int xa, int ya, int xb, int yb);  // pixels [xa, xb) x [ya, yb), clipped

  // The crease test of one tile. valley: how far the surface at a pixel (of 3x3 mean c) lies behind the
  // chord of its neighbours a, b at +-baseline_px along a direction, along the viewing ray, as a squared
  // fraction of the chord length (0 when unknown or in front; squared throughout, which orders alike). A
  // crease pixel has a valley above concave_ratio^2 that is a maximum along its direction (thinning); the
  // crease is then dilated by one pixel, so the thinned line has no diagonal gaps.
  void creaseTile(int tx, int ty);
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

}  // namespace naograsp::perception
