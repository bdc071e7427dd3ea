// Parts of one object seen on both sides of an occluder (occlusion.hpp).
#include "naograsp/perception/occlusion.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "perception/point_math.hpp"

namespace naograsp::perception {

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
    const double gap = std::sqrt(double(detail::dist2f(a, b)));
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
