// Target growth that respects geometry: colour growth over the unsaturated parts of the target that stops at
// depth discontinuities and concave creases (where one object meets another or the table). Organized clouds
// test concavity on the image (a second difference along four directions, our cheap stand-in for PCL's
// OrganizedEdgeDetection with integral-image normals); unorganized clouds test it on PCA normals of the
// link's ends, as LCCP does for supervoxel adjacency.
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>

#include "naograsp/perception/grow.hpp"
#include "perception/boundaries.hpp"
#include "perception/grid_index.hpp"
#include "perception/pixel_rect.hpp"

namespace naograsp::perception {

namespace {

bool conflicts(const std::uint8_t* v, const HsvRange& r, const GrowParams& p) {
  // & rather than &&: three cheap tests, no short-circuit branches (the loops over every above point).
  const int h = v[0];
  const bool in = r.h_lo <= r.h_hi ? ((h >= r.h_lo) & (h <= r.h_hi)) : ((h >= r.h_lo) | (h <= r.h_hi));
  return (v[1] >= p.conflict_saturation) & (v[2] >= r.v_lo) & !in;
}

using detail::boundingRect;
using Rect = detail::PixelRect;

using Grid = detail::GridIndex;

// A point of an unorganized cloud during the growth.
enum class PointState : std::uint8_t {
  kMayJoin,   // in the domain, not reached yet
  kBlocked,   // a clearly different saturated colour
  kInTarget,  // reached
};

// A pixel of an organized cloud during the growth.
enum class PixelState : std::uint8_t {
  kOutside,       // not in the domain
  kMayJoin,       // in the domain, classified, not reached yet
  kInTarget,      // reached (or joined afterwards: crease pixels touched, small print, holes)
  kCrease,        // on a concave crease: the growth does not cross it
  kOther,         // a clearly different saturated colour
  kOtherLeftOut,  // another colour, visited as a print region and left out (too large)
  kUnclassified,  // in the domain, its crease test not run yet (pixels are classified as the growth meets them)
};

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
  std::vector<PointState> state(allowed.size(), PointState::kMayJoin);
  for (std::size_t k = 0; k < allowed.size(); ++k)
    if (conflicts(&hsv[3 * k], range, p)) state[k] = PointState::kBlocked;
  std::vector<int> stack;
  for (int i : seed) {
    const int k = slot[std::size_t(i)];
    if (k < 0) continue;
    if (state[std::size_t(k)] != PointState::kInTarget) state[std::size_t(k)] = PointState::kInTarget, stack.push_back(k);
  }
  const float cut = float(p.concave_ratio) * 1.5f;  // two normals, each tilting by about the ratio
  while (!stack.empty()) {
    const int k = stack.back();
    stack.pop_back();
    const Xyz& a = cloud.xyz[std::size_t(allowed[std::size_t(k)])];
    grid.forNeighbours(a, [&](int j) {
      const int m = slot[std::size_t(j)];
      if (m < 0 || state[std::size_t(m)] != PointState::kMayJoin) return;
      const Xyz& b = cloud.xyz[std::size_t(j)];
      const Eigen::Vector3f d(b.x - a.x, b.y - a.y, b.z - a.z);
      const float len2 = d.squaredNorm();
      if (len2 > float(r2)) return;
      // Concave link: the normals face each other along it (n_a . d > 0 > n_b . d).
      if (len2 > 0) {
        const Eigen::Vector3f u = d / std::sqrt(len2);
        if (normal[std::size_t(k)].dot(u) - normal[std::size_t(m)].dot(u) > cut) return;
      }
      state[std::size_t(m)] = PointState::kInTarget;
      stack.push_back(m);
    });
  }
  std::vector<int> out;
  for (std::size_t k = 0; k < allowed.size(); ++k)
    if (state[k] == PointState::kInTarget) out.push_back(allowed[k]);
  for (int i : seed)
    if (slot[std::size_t(i)] < 0) out.push_back(i);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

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

std::vector<int> growTarget(const Cloud& cloud, const std::vector<int>& seed, const std::vector<int>& allowed,
                            const HsvRange& range, const GrowParams& p, const std::vector<std::uint8_t>* pre,
                            const PlaneFit* plane, double neighbour_m) {
  if (!p.enabled || !cloud.hasColor() || seed.empty()) return seed;
  const std::vector<std::uint8_t> own = pre ? std::vector<std::uint8_t>() : hsvOfPoints(cloud, allowed);
  return growTarget(cloud, seed, buildGrowDomain(cloud, allowed, pre ? *pre : own, plane, p), range, p, neighbour_m);
}

namespace {

// The growth over an organized cloud, as its steps: flood from the seed (classifying the pixels it meets),
// take the crease pixels it touched, join small regions of print of another colour, fill enclosed holes,
// and read the target out sorted. The pixels' states (PixelState) are the steps' shared record.
class OrganizedGrowth {
 public:
  OrganizedGrowth(const Cloud& cloud, const GrowDomain& domain, GrowDomain::Boundaries* bounds, const HsvRange& range,
                  const GrowParams& p)
      : cloud_(cloud), bounds_(bounds), range_(range), p_(p), W_(int(cloud.width)), H_(int(cloud.height)),
        tol2_(float(p.tolerance_m * p.tolerance_m)), state_(cloud.size(), PixelState::kOutside) {
    for (std::size_t k = 0; k < domain.idx.size(); ++k)
      state_[std::size_t(domain.idx[k])] =
          conflicts(&domain.hsv[3 * k], range, p) ? PixelState::kOther : PixelState::kUnclassified;
  }

  std::vector<int> run(const std::vector<int>& seed) {
    flood(seed);
    const std::size_t n_main = grown_.size();
    takeTouchedCreases();
    joinSmallPrint(n_main);
    // The target's rectangle, inclusive (the holes joined lie inside it, so it also bounds the output scan).
    const Rect rect = boundingRect(cloud_, grown_, 0);
    const int x0 = rect.x0, y0 = rect.y0, x1 = rect.x1 - 1, y1 = rect.y1 - 1;
    if (!grown_.empty()) fillHoles(x0, y0, x1, y1);
    return sortedTarget(x0, y0, x1, y1);
  }

 private:
  PixelState& at(int j) { return state_[std::size_t(j)]; }

  bool near(int i, int j) const {
    const Xyz& a = cloud_.xyz[std::size_t(i)];
    const Xyz& b = cloud_.xyz[std::size_t(j)];
    const float dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
    return dx * dx + dy * dy + dz * dz <= tol2_;
  }

  // A pixel met for the first time: a bottom-band pixel gets its colour verdict, a domain pixel its crease test.
  void classify(int j) {
    PixelState& st = at(j);
    if (st == PixelState::kOutside && bounds_ && bounds_->inBand(j)) {
      std::uint8_t v[3];
      hsvOfPixel(cloud_.rgba[std::size_t(j)], v);
      st = conflicts(v, range_, p_) ? PixelState::kOther : PixelState::kUnclassified;
    }
    if (st == PixelState::kUnclassified) st = bounds_ && bounds_->crease(j) ? PixelState::kCrease : PixelState::kMayJoin;
  }

  // Flood fill from the seed over the pixels that may join. One pass over each grown pixel's window: it
  // classifies the pixels it meets, grows into those that may join, and notes the crease pixels (kCrease)
  // and other-colour pixels within one pixel (kOther) that it touches, for the two steps after the growth
  // (which would otherwise scan every window again).
  void flood(const std::vector<int>& seed) {
    std::vector<int> stack;
    for (int i : seed) {
      if (at(i) == PixelState::kInTarget) continue;
      at(i) = PixelState::kInTarget;
      stack.push_back(i);
    }
    const int w = p_.window_px;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      grown_.push_back(i);
      const int x = i % W_, y = i / W_;
      for (int yy = std::max(0, y - w); yy <= std::min(H_ - 1, y + w); ++yy)
        for (int xx = std::max(0, x - w); xx <= std::min(W_ - 1, x + w); ++xx) {
          const int j = yy * W_ + xx;
          PixelState st = at(j);
          if (st == PixelState::kInTarget || !near(i, j)) continue;
          if (st == PixelState::kOutside || st == PixelState::kUnclassified) classify(j), st = at(j);
          if (st == PixelState::kMayJoin) {
            at(j) = PixelState::kInTarget;
            stack.push_back(j);
          } else if (st == PixelState::kCrease) {
            crease_touched_.push_back(j);
          } else if (st == PixelState::kOther && std::abs(xx - x) <= 1 && std::abs(yy - y) <= 1) {
            other_touched_.push_back(j);
          }
        }
    }
  }

  // The crease pixels next to the target belong to one side or the other: take those it touches (one step,
  // so the crease still separates the two sides).
  void takeTouchedCreases() {
    for (int j : crease_touched_)
      if (at(j) == PixelState::kCrease) at(j) = PixelState::kInTarget, grown_.push_back(j);
  }

  // Print of another colour at the target's edge (a picture on its side): a connected region of such
  // pixels reached from the target without crossing a crease joins when it is small beside the target
  // (at most a quarter); a neighbouring object of another colour is as large as an object. The starts are
  // the other-colour pixels next to the target: those the flood noted, and those next to the crease
  // pixels just taken (grown_ from n_main on). A visited pixel that stays out is marked kOtherLeftOut.
  void joinSmallPrint(std::size_t n_main) {
    for (std::size_t g = p_.window_px >= 1 ? n_main : 0; g < grown_.size(); ++g) {
      const int i = grown_[g], x = i % W_, y = i / W_;
      for (int yy = std::max(0, y - 1); yy <= std::min(H_ - 1, y + 1); ++yy)
        for (int xx = std::max(0, x - 1); xx <= std::min(W_ - 1, x + 1); ++xx) {
          const int j = yy * W_ + xx;
          if (at(j) == PixelState::kOther && near(i, j)) other_touched_.push_back(j);
        }
    }
    std::vector<int> comp, st;
    const std::size_t n0 = grown_.size();
    for (int j0 : other_touched_) {
      if (at(j0) != PixelState::kOther) continue;
      comp.clear();
      st.assign(1, j0);
      at(j0) = PixelState::kOtherLeftOut;
      while (!st.empty()) {
        const int q = st.back();
        st.pop_back();
        comp.push_back(q);
        const int qx = q % W_, qy = q / W_;
        for (int y2 = std::max(0, qy - 1); y2 <= std::min(H_ - 1, qy + 1); ++y2)
          for (int x2 = std::max(0, qx - 1); x2 <= std::min(W_ - 1, qx + 1); ++x2) {
            const int r2 = y2 * W_ + x2;
            if (at(r2) != PixelState::kOther || !near(q, r2)) continue;
            at(r2) = PixelState::kOtherLeftOut;
            st.push_back(r2);
          }
      }
      if (4 * comp.size() <= n0)
        for (int q : comp) at(q) = PixelState::kInTarget, grown_.push_back(q);
    }
  }

  // Holes: regions not in the target that it encloses (print of another colour, specular spots, crease
  // specks on a face). A 4-connected region of the target's rectangle [x0, x1] x [y0, y1] that does not
  // reach the rectangle's edge joins, as far as its pixels are in the domain and at the range of the target
  // around them (a hole through which the background shows stays out). A neighbouring object is never enclosed.
  void fillHoles(int x0, int y0, int x1, int y1) {
    const int rw = x1 - x0 + 1, rh = y1 - y0 + 1;
    std::vector<int> comp(std::size_t(rw) * std::size_t(rh), -1);  // -1 unvisited, -2 target
    for (int i : grown_) {
      const int y = i / W_, x = i - y * W_;
      comp[std::size_t(y - y0) * rw + std::size_t(x - x0)] = -2;
    }
    auto range = [](const Xyz& t) { return std::sqrt(double(t.x) * t.x + double(t.y) * t.y + double(t.z) * t.z); };
    std::vector<int> stack, members;
    for (int start = 0; start < rw * rh; ++start) {
      if (comp[std::size_t(start)] != -1) continue;
      members.clear();
      bool open = false;
      double ring_sum = 0, hole_sum = 0;
      int ring_n = 0, hole_n = 0;
      comp[std::size_t(start)] = start;
      stack.assign(1, start);
      while (!stack.empty()) {
        const int q = stack.back();
        stack.pop_back();
        members.push_back(q);
        const int qx = q % rw, qy = q / rw;
        if (qx == 0 || qy == 0 || qx == rw - 1 || qy == rh - 1) open = true;
        const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
        for (const auto& d : nb) {
          const int nx = qx + d[0], ny = qy + d[1];
          if (nx < 0 || ny < 0 || nx >= rw || ny >= rh) continue;
          const int o = ny * rw + nx;
          if (comp[std::size_t(o)] == -2) {
            ring_sum += range(cloud_.xyz[std::size_t((y0 + ny) * W_ + x0 + nx)]), ++ring_n;
          } else if (comp[std::size_t(o)] == -1) {
            comp[std::size_t(o)] = start;
            stack.push_back(o);
          }
        }
      }
      if (open || members.size() > grown_.size() / 4) continue;
      for (int q : members) {
        const int i = (y0 + q / rw) * W_ + x0 + q % rw;
        if (at(i) == PixelState::kOutside) continue;
        hole_sum += range(cloud_.xyz[std::size_t(i)]), ++hole_n;
      }
      if (hole_n == 0 || ring_n == 0 || std::abs(hole_sum / hole_n - ring_sum / ring_n) > 2 * p_.tolerance_m) continue;
      for (int q : members) {
        const int i = (y0 + q / rw) * W_ + x0 + q % rw;
        if (at(i) == PixelState::kOutside) continue;
        at(i) = PixelState::kInTarget;
        grown_.push_back(i);
      }
    }
  }

  // Sorted output by scanning the target's rectangle, branch-free (cheaper than sorting a compact region's
  // indices, and than testing every pixel of its rows). Every target pixel is in grown_ once, so that is the
  // count, and all of them lie in the rectangle.
  std::vector<int> sortedTarget(int x0, int y0, int x1, int y1) const {
    std::vector<int> out;
    if (grown_.empty()) return out;
    const std::size_t cap = grown_.size();
    out.resize(cap + 1);  // one slot more: the branch-free loop writes one past the last target pixel
    int* o = out.data();
    std::size_t m = 0;
    const PixelState* stp = state_.data();
    for (int y = y0; y <= y1; ++y)
      for (int j = y * W_ + x0, e = y * W_ + x1; j <= e; ++j) {
        o[m] = j;
        m += ((stp[j] == PixelState::kInTarget) & (m < cap)) ? 1 : 0;  // never past the buffer, even if the count were wrong
      }
    out.resize(m);
    return out;
  }

  const Cloud& cloud_;
  GrowDomain::Boundaries* bounds_;  // null: no boundary test (no creases, no bottom band)
  const HsvRange& range_;
  const GrowParams& p_;
  const int W_, H_;
  const float tol2_;
  std::vector<PixelState> state_;
  std::vector<int> grown_;                          // the target's pixels, in the order they joined
  std::vector<int> crease_touched_, other_touched_;  // noted by the flood for the steps after it
};

}  // namespace

std::vector<int> growTarget(const Cloud& cloud, const std::vector<int>& seed, const GrowDomain& domain,
                            const HsvRange& range, const GrowParams& p, double neighbour_m) {
  if (!p.enabled || !cloud.hasColor() || seed.empty()) return seed;
  if (!cloud.organized()) return growUnorganized(cloud, seed, domain.idx, range, p, domain.hsv, neighbour_m);
  return OrganizedGrowth(cloud, domain, domain.boundaries_.get(), range, p).run(seed);
}

}  // namespace naograsp::perception
