#include "naograsp/kinematics/workspace.hpp"

#include "naograsp/core/ply.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <queue>
#include <sstream>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/kinematics/inverse.hpp"

namespace naograsp::kinematics {

namespace {

constexpr double kMaxCells = 2e7;

// Membership of a hand point in the reachable set: some sampled elbow yaw gives an in-limits solution.
bool reachableByIk(const ArmModel& model, const Vec3& p, int samples) {
  if ((p - model.shoulderPosition()).norm() > model.maxReach()) return false;
  const double lo = model.lowerLimits()[2], hi = model.upperLimits()[2];
  std::array<JointVector, 4> sols;
  for (int i = 0; i < samples; ++i) {
    const double q3 = lo + (hi - lo) * i / (samples - 1);
    const int n = positionIkAtElbowYaw(model, p, q3, 0.0, sols);
    for (int k = 0; k < n; ++k)
      if (model.withinLimits(sols[k], 1e-10)) return true;
  }
  // Thin regions near the boundary: the full position IK (with its numerical fallback) decides.
  return solvePositionIk(model, p, (model.lowerLimits() + model.upperLimits()) / 2).ok();
}

struct Grid {
  Vec3 origin;
  Eigen::Vector3i dims;
};

Grid gridAroundShoulder(const ArmModel& model, double spacing_m, const char* what) {
  if (!(spacing_m > 0.0) || !std::isfinite(spacing_m))
    throw ConfigError(std::string(what) + " = " + std::to_string(spacing_m) + " (must be > 0)");
  const double r = model.maxReach() + spacing_m;
  const int n = static_cast<int>(std::ceil(2.0 * r / spacing_m));
  if (static_cast<double>(n) * n * n > kMaxCells)
    throw ConfigError(std::string(what) + " = " + std::to_string(spacing_m) + " gives " + std::to_string(n) +
                      "^3 cells (at most 2e7 allowed)");
  Grid g;
  g.origin = model.shoulderPosition() - Vec3::Constant(r);
  g.dims = Eigen::Vector3i::Constant(n);
  return g;
}

// 1-D squared distance transform (Felzenszwalb & Huttenlocher 2012, "Distance Transforms of Sampled
// Functions"), in place on f with stride; work buffers v, z, d sized n (+1).
void edt1d(float* f, int n, std::size_t stride, std::vector<int>& v, std::vector<double>& z, std::vector<double>& d) {
  const double inf = std::numeric_limits<double>::infinity();
  int k = 0;
  v[0] = 0;
  z[0] = -inf;
  z[1] = inf;
  auto fq = [&](int q) { return static_cast<double>(f[q * stride]); };
  for (int q = 1; q < n; ++q) {
    if (!std::isfinite(fq(q))) continue;
    if (!std::isfinite(fq(v[0])) && k == 0) {
      v[0] = q;
      continue;
    }
    double s;
    while (true) {
      s = ((fq(q) + q * q) - (fq(v[k]) + v[k] * v[k])) / (2.0 * (q - v[k]));
      if (s <= z[k] && k > 0) {
        --k;
        continue;
      }
      break;
    }
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = inf;
  }
  if (!std::isfinite(fq(v[0]))) return;  // no finite value on this line
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (z[k + 1] < q) ++k;
    d[q] = (q - v[k]) * (q - v[k]) + fq(v[k]);
  }
  for (int q = 0; q < n; ++q) f[q * stride] = static_cast<float>(d[q]);
}

}  // namespace

std::vector<Vec3> sampleWorkspaceJointGrid(const ArmModel& model, double step_rad, const ProgressFn& progress) {
  if (!(step_rad > 0.0) || !(step_rad <= kPi))
    throw ConfigError("workspace step = " + std::to_string(step_rad) + " rad (must be in (0, pi])");
  int counts[4];
  double total = 1.0;
  for (int i = 0; i < 4; ++i) {
    const double range = model.upperLimits()[i] - model.lowerLimits()[i];
    counts[i] = std::max(2, static_cast<int>(std::ceil(range / step_rad)) + 1);
    total *= counts[i];
  }
  if (total > kMaxCells)
    throw ConfigError("workspace step = " + std::to_string(step_rad) + " rad gives " +
                      std::to_string(static_cast<long long>(total)) + " samples (at most 2e7 allowed)");
  std::vector<Vec3> out;
  out.reserve(static_cast<std::size_t>(total));
  ArmData data(model);
  JointVector q = JointVector::Zero(model.dof());
  auto at = [&](int i, int k) {
    return model.lowerLimits()[i] + (model.upperLimits()[i] - model.lowerLimits()[i]) * k / (counts[i] - 1);
  };
  for (int a = 0; a < counts[0]; ++a) {
    for (int b = 0; b < counts[1]; ++b)
      for (int c = 0; c < counts[2]; ++c)
        for (int d = 0; d < counts[3]; ++d) {
          q[0] = at(0, a);
          q[1] = at(1, b);
          q[2] = at(2, c);
          q[3] = at(3, d);
          forwardKinematics(model, q, data);
          out.push_back(data.T_torso_link[static_cast<int>(ArmLink::kHand)].translation());
        }
    if (progress) progress(static_cast<std::size_t>(a) + 1, static_cast<std::size_t>(counts[0]), "joint grid");
  }
  return out;
}

std::vector<Vec3> sampleWorkspaceGeometric(const ArmModel& model, double spacing_m, const ProgressFn& progress) {
  const Grid g = gridAroundShoulder(model, spacing_m, "workspace spacing_m");
  std::vector<Vec3> out;
  for (int z = 0; z < g.dims.z(); ++z) {
    for (int y = 0; y < g.dims.y(); ++y)
      for (int x = 0; x < g.dims.x(); ++x) {
        const Vec3 p = g.origin + spacing_m * Vec3(x + 0.5, y + 0.5, z + 0.5);
        if (reachableByIk(model, p, 64)) out.push_back(p);
      }
    if (progress) progress(static_cast<std::size_t>(z) + 1, static_cast<std::size_t>(g.dims.z()), "IK grid");
  }
  return out;
}

void writeWorkspacePcd(const std::string& path, const std::vector<Vec3>& points) {
  std::ostringstream os;
  os << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
     << "COUNT 1 1 1\nWIDTH " << points.size() << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << points.size()
     << "\nDATA binary\n";
  std::string out = os.str();
  const std::size_t header = out.size();
  out.resize(header + points.size() * 12);
  char* dst = &out[header];
  for (const Vec3& p : points) {
    const float v[3] = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
    std::memcpy(dst, v, 12);
    dst += 12;
  }
  writeFileAtomic(path, out);
}

void writeWorkspacePly(const std::string& path, const std::vector<Vec3>& points) {
  PlyCloud c;
  c.comment = "naograsp hand workspace (torso frame, m)";
  c.points = points;
  writeFileAtomic(path, encodePly(c, PlyFormat::kBinary));
}

void writeWorkspaceCloud(const std::string& path, const std::vector<Vec3>& points) {
  auto ends = [&](const char* ext) {
    const std::size_t n = std::strlen(ext);
    if (path.size() < n) return false;
    std::string tail = path.substr(path.size() - n);
    std::transform(tail.begin(), tail.end(), tail.begin(), [](unsigned char c) { return std::tolower(c); });
    return tail == ext;
  };
  if (ends(".pcd")) return writeWorkspacePcd(path, points);
  if (ends(".ply")) return writeWorkspacePly(path, points);
  throw ConfigError(path + ": unknown point cloud extension (must be .pcd or .ply)");
}

ReachabilityMap ReachabilityMap::build(const ArmModel& model, double voxel_m, const ProgressFn& progress) {
  const Grid g = gridAroundShoulder(model, voxel_m, "reachability voxel_m");
  ReachabilityMap m;
  m.voxel_m_ = voxel_m;
  m.origin_ = g.origin;
  m.dims_ = g.dims;
  const std::size_t total = static_cast<std::size_t>(g.dims.x()) * g.dims.y() * g.dims.z();
  m.reachable_.assign(total, 0);
  m.distance_m_.assign(total, std::numeric_limits<float>::infinity());
  for (int z = 0; z < g.dims.z(); ++z) {
    for (int y = 0; y < g.dims.y(); ++y)
      for (int x = 0; x < g.dims.x(); ++x) {
        const Vec3 p = g.origin + voxel_m * Vec3(x + 0.5, y + 0.5, z + 0.5);
        if (reachableByIk(model, p, 64)) {
          m.reachable_[m.index(x, y, z)] = 1;
          m.distance_m_[m.index(x, y, z)] = 0.0f;
          ++m.reachable_count_;
        }
      }
    if (progress) progress(static_cast<std::size_t>(z) + 1, static_cast<std::size_t>(g.dims.z()), "reachability map");
  }
  if (m.reachable_count_ == 0) throw ConfigError("reachability map: no reachable voxel (voxel_m too large?)");
  const int nmax = std::max({g.dims.x(), g.dims.y(), g.dims.z()});
  std::vector<int> v(nmax + 1);
  std::vector<double> zb(nmax + 2), d(nmax + 1);
  const std::size_t sx = 1, sy = g.dims.x(), sz = static_cast<std::size_t>(g.dims.x()) * g.dims.y();
  for (int z = 0; z < g.dims.z(); ++z)
    for (int y = 0; y < g.dims.y(); ++y) edt1d(&m.distance_m_[m.index(0, y, z)], g.dims.x(), sx, v, zb, d);
  for (int z = 0; z < g.dims.z(); ++z)
    for (int x = 0; x < g.dims.x(); ++x) edt1d(&m.distance_m_[m.index(x, 0, z)], g.dims.y(), sy, v, zb, d);
  for (int y = 0; y < g.dims.y(); ++y)
    for (int x = 0; x < g.dims.x(); ++x) edt1d(&m.distance_m_[m.index(x, y, 0)], g.dims.z(), sz, v, zb, d);
  for (float& f : m.distance_m_) f = static_cast<float>(std::sqrt(static_cast<double>(f)) * voxel_m);
  return m;
}

bool ReachabilityMap::isReachable(const Vec3& p) const {
  const Vec3 c = (p - origin_) / voxel_m_;
  const int x = static_cast<int>(std::floor(c.x())), y = static_cast<int>(std::floor(c.y())),
            z = static_cast<int>(std::floor(c.z()));
  if (!p.allFinite() || x < 0 || y < 0 || z < 0 || x >= dims_.x() || y >= dims_.y() || z >= dims_.z()) return false;
  return reachable_[index(x, y, z)] != 0;
}

double ReachabilityMap::distanceToReachable(const Vec3& p) const {
  if (!p.allFinite()) return std::numeric_limits<double>::infinity();
  const Vec3 lo = origin_, hi = origin_ + voxel_m_ * dims_.cast<double>();
  const Vec3 clamped = p.cwiseMax(lo).cwiseMin(hi);
  const double outside = (p - clamped).norm();
  const Vec3 c = (clamped - origin_) / voxel_m_;
  const int x = std::clamp(static_cast<int>(std::floor(c.x())), 0, dims_.x() - 1);
  const int y = std::clamp(static_cast<int>(std::floor(c.y())), 0, dims_.y() - 1);
  const int z = std::clamp(static_cast<int>(std::floor(c.z())), 0, dims_.z() - 1);
  return outside + distance_m_[index(x, y, z)];
}

std::vector<Vec3> ReachabilityMap::reachableCentres() const {
  std::vector<Vec3> out;
  out.reserve(reachable_count_);
  for (int z = 0; z < dims_.z(); ++z)
    for (int y = 0; y < dims_.y(); ++y)
      for (int x = 0; x < dims_.x(); ++x)
        if (reachable_[index(x, y, z)]) out.push_back(origin_ + voxel_m_ * Vec3(x + 0.5, y + 0.5, z + 0.5));
  return out;
}

ReachDistance distanceToReachable(const ArmModel& model, const Vec3& p, const ReachDistanceOptions& options) {
  const int n = model.dof();
  ReachDistance out;
  const JointVector mid = (model.lowerLimits() + model.upperLimits()) / 2;
  out.nearest_q = mid;
  if (!p.allFinite()) {
    out.lower_bound_m = out.upper_bound_m = std::numeric_limits<double>::infinity();
    return out;
  }
  const auto inside = solvePositionIk(model, p, mid);
  if (inside.ok()) {
    out.nearest_q = inside.value();
    out.nearest_point = handPosition(model, out.nearest_q);
    out.converged = true;
    return out;
  }
  // Bounds on the distance from the hand point to each joint axis (for the second derivatives).
  std::array<double, 5> lever{};
  lever[0] = lever[1] = model.maxReach();
  lever[2] = lever[3] = model.handOffsetFromElbow().norm();
  lever[4] = model.handOffsetFromWrist().norm();
  struct Box {
    double lb;
    int split;  // dimension with the largest share of the bound's slack
    std::array<double, 5> lo, hi;
  };
  auto cmp = [](const Box& a, const Box& b) { return a.lb > b.lb; };
  std::vector<Box> heap;
  heap.reserve(static_cast<std::size_t>(std::min(options.max_boxes, 1 << 16)) + 1);
  ArmData data(model);
  JointVector q(n);
  double ub = std::numeric_limits<double>::infinity();
  // Bound of one box (evaluates FK and the Jacobian at its centre, updating the upper bound) and the
  // dimension to split.
  auto bound = [&](Box& box) {
    std::array<double, 5> h{};
    for (int i = 0; i < n; ++i) {
      q[i] = 0.5 * (box.lo[i] + box.hi[i]);
      h[i] = 0.5 * (box.hi[i] - box.lo[i]);
    }
    computeJacobian(model, q, data);
    const Vec3 x = data.T_torso_link[static_cast<int>(ArmLink::kHand)].translation();
    const Vec3 r = p - x;
    const double d = r.norm();
    if (d < ub) {
      ub = d;
      out.nearest_q = q;
      out.nearest_point = x;
    }
    const Vec3 u = d > 1e-15 ? Vec3(r / d) : Vec3::Zero();
    // The elbow yaw's lever shrinks as the arm straightens: the hand's distance from the upper-arm axis is
    // |(sin q4 h_x, h_z)| (wrist yaw 0; plus h_z for a wrist yaw), bounded over the box's elbow roll range.
    std::array<double, 5> lv = lever;
    {
      const double a = box.lo[3], c = box.hi[3];
      const double smax = (a <= kPi / 2 && c >= kPi / 2) || (a <= -kPi / 2 && c >= -kPi / 2)
                              ? 1.0
                              : std::max(std::abs(std::sin(a)), std::abs(std::sin(c)));
      const Vec3 ho = model.handOffsetFromElbow();
      // With a wrist yaw the offset's y and z parts are each at most |h_z|.
      const double hz = std::abs(ho.z());
      lv[2] = std::min(lever[2], std::hypot(smax * ho.x() + (n == 5 ? hz : 0.0), hz));
    }
    double first = 0.0, second = 0.0, best_w = -1.0;
    box.split = 0;
    for (int i = 0; i < n; ++i) {
      const Vec3 Ji = data.jacobian.block<3, 1>(0, i);
      const double gi = d > 1e-15 ? std::abs(u.dot(Ji)) : Ji.norm();
      double si = 0.0;
      for (int j = 0; j < n; ++j) si += lv[std::max(i, j)] * h[j];
      first += gi * h[i];
      second += 0.5 * si * h[i];
      const double wi = h[i] * (gi + si);  // this dimension's share of the bound's slack
      if (wi > best_w) {
        best_w = wi;
        box.split = i;
      }
    }
    box.lb = std::max(0.0, d - first - second);
  };
  // A good upper bound early keeps the tree small: projected Gauss-Newton descent of |p - FK(q)| from a
  // few in-limit starts (the box centres of a 2^n split of the limits).
  auto descend = [&](JointVector qd) {
    for (int it = 0; it < 30; ++it) {
      computeJacobian(model, qd, data);
      const Vec3 x = data.T_torso_link[static_cast<int>(ArmLink::kHand)].translation();
      const Vec3 r = p - x;
      if (r.norm() < ub) {
        ub = r.norm();
        out.nearest_q = qd;
        out.nearest_point = x;
      }
      const Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 5> J = data.jacobian.topRows<3>();
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 5, 5> A = J.transpose() * J;
      A.diagonal().array() += 1e-4;
      const JointVector step = A.ldlt().solve(J.transpose() * r);
      const JointVector next = model.clampToLimits(qd + step);
      if ((next - qd).norm() < 1e-9) break;
      qd = next;
    }
  };
  for (int corner = 0; corner < (1 << n); ++corner) {
    JointVector qs(n);
    for (int i = 0; i < n; ++i) {
      const double lo = model.lowerLimits()[i], hi = model.upperLimits()[i];
      qs[i] = lo + (hi - lo) * ((corner >> i & 1) ? 0.75 : 0.25);
    }
    descend(qs);
  }
  Box root;
  for (int i = 0; i < n; ++i) {
    root.lo[i] = model.lowerLimits()[i];
    root.hi[i] = model.upperLimits()[i];
  }
  bound(root);
  heap.push_back(root);
  out.boxes = 1;
  double lb = root.lb;
  while (!heap.empty()) {
    std::pop_heap(heap.begin(), heap.end(), cmp);
    Box box = heap.back();
    heap.pop_back();
    lb = box.lb;
    if (ub - lb <= options.tolerance_m || out.boxes >= options.max_boxes) {
      heap.push_back(box);  // keeps the popped bound as the certified minimum
      break;
    }
    const int s = box.split;
    const double m = 0.5 * (box.lo[s] + box.hi[s]);
    Box a = box, b = box;
    a.hi[s] = m;
    b.lo[s] = m;
    for (Box* c : {&a, &b}) {
      bound(*c);
      ++out.boxes;
      c->lb = std::max(c->lb, lb);  // a child's true minimum is at least its parent's bound
      heap.push_back(*c);
      std::push_heap(heap.begin(), heap.end(), cmp);
    }
  }
  out.lower_bound_m = std::min(lb, ub);
  out.upper_bound_m = ub;
  out.converged = ub - out.lower_bound_m <= options.tolerance_m;
  return out;
}

}  // namespace naograsp::kinematics
