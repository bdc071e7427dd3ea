// The occupancy map over octomap::OcTree, with our fast scan insertion beside OctoMap's stock one.
#include "naograsp/mapping/occupancy_map.hpp"

#include "naograsp/core/config_table.hpp"

#include <octomap/OcTree.h>

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <octomap/octomap.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <unordered_set>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/timer.hpp"
#include "naograsp/core/yaml_util.hpp"

namespace naograsp::mapping {

namespace {

void applyConfig(octomap::OcTree& tree, const MapConfig& c) {
  tree.setProbHit(c.prob_hit);
  tree.setProbMiss(c.prob_miss);
  tree.setClampingThresMin(c.clamp_min);
  tree.setClampingThresMax(c.clamp_max);
  tree.setOccupancyThres(c.occupancy_threshold);
}

// OctoMap's key of a coordinate along one axis (octomap::OcTreeKey uses 16 bits, centred at 2^15).
constexpr int kTreeMaxVal = 32768;

// Morton code of an octree key, in OctoMap's child order: at tree level b (bit b of each coordinate, 15 at
// the root), child index = x_b | y_b << 1 | z_b << 2.
std::uint64_t spread3(std::uint64_t v) {
  v &= 0xffff;
  v = (v | (v << 16)) & 0x0000ff0000ffULL;
  v = (v | (v << 8)) & 0x00f00f00f00fULL;
  v = (v | (v << 4)) & 0x0c30c30c30c3ULL;
  v = (v | (v << 2)) & 0x249249249249ULL;
  return v;
}
std::uint64_t morton(const octomap::OcTreeKey& k) { return spread3(k[0]) | (spread3(k[1]) << 1) | (spread3(k[2]) << 2); }
std::uint16_t compact3(std::uint64_t v) {
  v &= 0x249249249249ULL;
  v = (v | (v >> 2)) & 0x0c30c30c30c3ULL;
  v = (v | (v >> 4)) & 0x00f00f00f00fULL;
  v = (v | (v >> 8)) & 0x0000ff0000ffULL;
  v = (v | (v >> 16)) & 0xffff;
  return static_cast<std::uint16_t>(v);
}
octomap::OcTreeKey unmorton(std::uint64_t m) {
  return octomap::OcTreeKey(compact3(m), compact3(m >> 1), compact3(m >> 2));
}

// LSD radix sort on 16-bit digits, skipping the digits above the highest bit that differs.
void radixSort(std::vector<std::uint64_t>& a, std::vector<std::uint64_t>& tmp) {
  if (a.size() < 2) return;
  std::uint64_t diff = 0;
  for (std::uint64_t v : a) diff |= v ^ a[0];
  int passes = 0;
  while (diff) {
    ++passes;
    diff >>= 16;
  }
  tmp.resize(a.size());
  std::vector<std::uint32_t> count(1 << 16);
  for (int pass = 0; pass < passes; ++pass) {
    const int shift = 16 * pass;
    std::fill(count.begin(), count.end(), 0);
    for (std::uint64_t v : a) ++count[(v >> shift) & 0xffff];
    std::uint32_t sum = 0;
    for (auto& c : count) {
      const std::uint32_t n = c;
      c = sum;
      sum += n;
    }
    for (std::uint64_t v : a) tmp[count[(v >> shift) & 0xffff]++] = v;
    a.swap(tmp);
  }
}

// Applies sorted updates (code = morton << 1 | hit) below `node` at `depth` (0 = root) in one descent:
// every node on the touched paths is visited once (instead of once per key), and the inner occupancy of
// exactly those nodes is refreshed on the way up. Node creation and expansion of pruned leaves follow
// OccupancyOcTreeBase::updateNodeRecurs.
void applySorted(octomap::OcTree& tree, octomap::OcTreeNode* node, bool just_created, int depth,
                 const std::uint64_t* b, const std::uint64_t* e, float miss, float hit) {
  const int tree_depth = static_cast<int>(tree.getTreeDepth());
  if (depth == tree_depth) {
    for (const std::uint64_t* p = b; p != e; ++p) tree.updateNodeLogOdds(node, (*p & 1) ? hit : miss);
    return;
  }
  const int shift = 1 + 3 * (tree_depth - 1 - depth);
  for (const std::uint64_t* p = b; p != e;) {
    const unsigned idx = static_cast<unsigned>((*p >> shift) & 7);
    const std::uint64_t* q = p + 1;
    while (q != e && ((*q >> shift) & 7) == idx) ++q;
    bool created = false;
    if (!tree.nodeChildExists(node, idx)) {
      if (!tree.nodeHasChildren(node) && !just_created) {
        tree.expandNode(node);
      } else {
        tree.createNodeChild(node, idx);
        created = true;
      }
    }
    applySorted(tree, tree.getNodeChild(node, idx), created, depth + 1, p, q, miss, hit);
    p = q;
  }
  node->updateOccupancyChildren();
}

}  // namespace

namespace {

const config::Fields<MapConfig>& mapFields() {
  using config::rule;
  static const auto t =
      config::Fields<MapConfig>()
          .rule("resolution_m", &MapConfig::resolution_m,
                rule([](double v) { return v >= 0.002 && v <= 1.0; },
                     "must be in [0.002, 1] m (finer than the Kinect's depth resolution only multiplies the work)"))
          .rule("max_range_m", &MapConfig::max_range_m,
                rule([](double v) { return std::isfinite(v); }, "must be finite; <= 0 means no limit"))
          .rule("prob_hit", &MapConfig::prob_hit, rule([](double v) { return v > 0.5 && v < 1.0; }, "must be in (0.5, 1)"))
          .rule("prob_miss", &MapConfig::prob_miss, rule([](double v) { return v > 0.0 && v < 0.5; }, "must be in (0, 0.5)"))
          .rule("clamp_min", &MapConfig::clamp_min, rule([](double v) { return v > 0.0 && v < 1.0; }, "must be in (0, 1)"))
          .rule("clamp_max", &MapConfig::clamp_max, rule([](double v) { return v < 1.0; }, "must be in (clamp_min, 1)"))
          .rule("occupancy_threshold", &MapConfig::occupancy_threshold,
                rule([](double v) { return v > 0.0 && v < 1.0; }, "must be in (0, 1)"))
          .rule("exclude_margin_m", &MapConfig::exclude_margin_m,
                rule([](double v) { return v >= 0.0 && v <= 0.05; },
                     "must be in [0, 0.05] m: a margin round the target's box and the arm's solids, beyond which "
                     "other objects would be cut out of the map"));
  return t;
}

}  // namespace

void MapConfig::validate(const std::string& source) const {
  mapFields().check(*this, source);
  checkField(source, "clamp_max", clamp_max > clamp_min, clamp_max, "must be in (clamp_min, 1)");
}

MapConfig loadMapConfig(const std::string& path) {
  const YAML::Node root = loadYamlFile(path);
  YamlMap m(root, path);
  MapConfig c;
  mapFields().read(m, c);
  m.finish();
  c.validate(path);
  return c;
}

std::string toYaml(const MapConfig& c) { return mapFields().block(c); }

struct OccupancyMap::Impl {
  std::shared_ptr<octomap::OcTree> tree;
  std::vector<std::uint8_t> scratch;  // dense flags for kFast, reused between scans
  std::vector<std::uint32_t> free_cells;
  std::vector<std::uint32_t> hit_cells;
  std::vector<std::uint64_t> codes, codes_tmp;
};

OccupancyMap::OccupancyMap(const MapConfig& config) : config_(config), impl_(std::make_unique<Impl>()) {
  config_.validate();
  impl_->tree = std::make_shared<octomap::OcTree>(config_.resolution_m);
  applyConfig(*impl_->tree, config_);
}

OccupancyMap::~OccupancyMap() = default;
OccupancyMap::OccupancyMap(OccupancyMap&&) noexcept = default;
OccupancyMap& OccupancyMap::operator=(OccupancyMap&&) noexcept = default;

const octomap::OcTree* OccupancyMap::octree() const { return impl_->tree.get(); }

std::shared_ptr<const octomap::OcTree> OccupancyMap::sharedOctree() const { return impl_->tree; }

double rayStepBudget() {
  const char* s = std::getenv("NAOGRASP_MAX_RAY_STEPS");
  if (s && *s) {
    char* end = nullptr;
    const double v = std::strtod(s, &end);
    if (end && *end == '\0' && v >= 1 && std::isfinite(v)) return std::floor(v);
  }
  return 2e9;
}

OccupancyMap::InsertEstimate OccupancyMap::estimateInsert(const std::vector<Vec3>& points_torso,
                                                         const Vec3& origin) const {
  const double inv_res = 1.0 / config_.resolution_m;
  const double max_range = config_.max_range_m;
  InsertEstimate est;
  Vec3 lo = origin, hi = origin;
  for (const Vec3& p : points_torso) {
    if (!p.allFinite()) continue;
    Vec3 d = p - origin;
    const double len = d.norm();
    if (max_range > 0.0 && len > max_range) d *= max_range / len;
    est.ray_steps += d.cwiseAbs().sum() * inv_res + 1.0;
    lo = lo.cwiseMin(origin + d);
    hi = hi.cwiseMax(origin + d);
  }
  const Vec3 span = (hi - lo) * inv_res + Vec3::Ones();
  est.cells = std::min(est.ray_steps, span.x() * span.y() * span.z());
  return est;
}

namespace {

/// OctoMap's insertPointCloud(cloud, origin, max_range, lazy, discretize) in chunks of rays, polling `cancel`
/// between chunks and while the updates are applied: the same key sets (the union over the chunks, occupied
/// cells preferred over free ones), the same updates. False when cancelled.
bool insertChunked(octomap::OcTree& tree, const octomap::Pointcloud& cloud, const octomap::point3d& origin,
                   double max_range, bool lazy, bool discretize, const CancelFn& cancel) {
  constexpr std::size_t kChunk = 1024;  // rays between cancel polls: a small share of a scan at any resolution
  octomap::KeySet free_cells, occupied_cells;
  for (std::size_t b = 0; b < cloud.size(); b += kChunk) {
    if (cancelled(cancel)) return false;
    octomap::Pointcloud part;
    const std::size_t e = std::min(cloud.size(), b + kChunk);
    part.reserve(e - b);
    for (std::size_t i = b; i < e; ++i) part.push_back(cloud[i]);
    if (discretize)
      tree.computeDiscreteUpdate(part, origin, free_cells, occupied_cells, max_range);
    else
      tree.computeUpdate(part, origin, free_cells, occupied_cells, max_range);
  }
  for (const auto& k : occupied_cells) free_cells.erase(k);
  std::size_t n = 0;
  for (const auto& k : free_cells) {
    if ((++n & 0xffff) == 0 && cancelled(cancel)) return false;
    tree.updateNode(k, false, lazy);
  }
  for (const auto& k : occupied_cells) {
    if ((++n & 0xffff) == 0 && cancelled(cancel)) return false;
    tree.updateNode(k, true, lazy);
  }
  return true;
}

}  // namespace

InsertStats OccupancyMap::insertScan(const std::vector<Vec3>& points_torso, const Vec3& sensor_origin_torso,
                                     InsertMethod method, const CancelFn& cancel) {
  Stopwatch watch;
  octomap::OcTree& tree = *impl_->tree;
  InsertStats st;
  st.input_points = points_torso.size();
  const double max_range = config_.max_range_m;
  const octomap::point3d origin(static_cast<float>(sensor_origin_torso.x()), static_cast<float>(sensor_origin_torso.y()),
                                static_cast<float>(sensor_origin_torso.z()));

  if (method == InsertMethod::kStock) {
    octomap::Pointcloud cloud;
    cloud.reserve(points_torso.size());
    for (const Vec3& p : points_torso) {
      if (!p.allFinite()) continue;
      cloud.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
    }
    st.finite_points = cloud.size();
    st.endpoint_voxels = cloud.size();
    st.cancelled = !insertChunked(tree, cloud, origin, max_range > 0 ? max_range : -1.0, false, false, cancel);
    st.elapsed_ms = watch.elapsedMs();
    return st;
  }

  // kFast. Pass 1: the end point of every ray (cut at max range), as an integer voxel index, and the
  // bounding box of all indices including the origin's.
  const double res = config_.resolution_m;
  const double inv_res = 1.0 / res;
  octomap::OcTreeKey origin_key;
  if (!tree.coordToKeyChecked(origin, origin_key))
    throw ConfigError("insertScan: sensor origin outside the octree's addressable range");
  struct End {
    std::int32_t k[3];
    bool hit;
  };
  std::vector<End> ends;
  ends.reserve(points_torso.size());
  std::int32_t lo[3] = {origin_key[0], origin_key[1], origin_key[2]};
  std::int32_t hi[3] = {origin_key[0], origin_key[1], origin_key[2]};
  const double limit = kTreeMaxVal - 1;
  for (const Vec3& p : points_torso) {
    if (!p.allFinite()) continue;
    ++st.finite_points;
    Vec3 e = p;
    bool hit = true;
    if (max_range > 0.0) {
      const Vec3 d = p - sensor_origin_torso;
      const double len = d.norm();
      if (len > max_range) {
        e = sensor_origin_torso + d * (max_range / len);
        hit = false;
      }
    }
    End end;
    bool inside = true;
    for (int a = 0; a < 3; ++a) {
      const double u = std::floor(e[a] * inv_res);
      if (!(std::abs(u) < limit)) inside = false;
      end.k[a] = static_cast<std::int32_t>(u) + kTreeMaxVal;
    }
    if (!inside) continue;
    end.hit = hit;
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], end.k[a]);
      hi[a] = std::max(hi[a], end.k[a]);
    }
    ends.push_back(end);
  }

  const std::int64_t nx = hi[0] - lo[0] + 1, ny = hi[1] - lo[1] + 1, nz = hi[2] - lo[2] + 1;
  const std::int64_t n_cells = nx * ny * nz;
  st.scratch_cells = static_cast<std::size_t>(n_cells);
  constexpr std::int64_t kMaxDenseCells = std::int64_t(1) << 27;  // 128 MiB of flags
  if (n_cells > kMaxDenseCells) {
    // A scan spanning more than the dense scratch grid allows: OctoMap's discretized insert computes the
    // same cell sets with hash sets.
    octomap::Pointcloud cloud;
    for (const Vec3& p : points_torso)
      if (p.allFinite()) cloud.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
    st.cancelled = !insertChunked(tree, cloud, origin, max_range > 0 ? max_range : -1.0, true, true, cancel);
    if (!st.cancelled) tree.updateInnerOccupancy();
    st.endpoint_voxels = cloud.size();
    st.elapsed_ms = watch.elapsedMs();
    return st;
  }

  constexpr std::uint8_t kHit = 1, kFree = 2, kCast = 4;
  auto& flags = impl_->scratch;
  flags.assign(static_cast<std::size_t>(n_cells), 0);
  auto index = [&](std::int64_t x, std::int64_t y, std::int64_t z) { return static_cast<std::uint32_t>((z * ny + y) * nx + x); };
  auto& free_cells = impl_->free_cells;
  auto& hit_cells = impl_->hit_cells;
  free_cells.clear();
  hit_cells.clear();

  // Origin in local voxel units (cell i spans [i, i+1)).
  double u0[3];
  for (int a = 0; a < 3; ++a) u0[a] = sensor_origin_torso[a] * inv_res + kTreeMaxVal - lo[a];
  const std::int64_t c0[3] = {origin_key[0] - lo[0], origin_key[1] - lo[1], origin_key[2] - lo[2]};

  std::size_t rays = 0;
  for (const End& e : ends) {
    if ((++rays & 0xfff) == 0 && cancelled(cancel)) {
      st.cancelled = true;  // nothing applied to the tree yet
      st.elapsed_ms = watch.elapsedMs();
      return st;
    }
    const std::int64_t c1[3] = {e.k[0] - lo[0], e.k[1] - lo[1], e.k[2] - lo[2]};
    const std::uint32_t i1 = index(c1[0], c1[1], c1[2]);
    // One ray per distinct end voxel: the first point of a voxel casts, the others only count.
    if (e.hit && !(flags[i1] & kHit)) {
      flags[i1] |= kHit;
      hit_cells.push_back(i1);
    }
    if (flags[i1] & kCast) continue;
    flags[i1] |= kCast;
    // Amanatides & Woo, "A fast voxel traversal algorithm for ray tracing" (Eurographics 1987), from the
    // origin to the end voxel's centre; every cell before the end voxel is free.
    std::int64_t c[3] = {c0[0], c0[1], c0[2]};
    double t_max[3], t_delta[3];
    int step[3];
    for (int a = 0; a < 3; ++a) {
      const double d = (c1[a] + 0.5) - u0[a];
      if (d > 0) {
        step[a] = 1;
        t_delta[a] = 1.0 / d;
        t_max[a] = (c[a] + 1 - u0[a]) * t_delta[a];
      } else if (d < 0) {
        step[a] = -1;
        t_delta[a] = -1.0 / d;
        t_max[a] = (u0[a] - c[a]) * t_delta[a];
      } else {
        step[a] = 0;
        t_delta[a] = std::numeric_limits<double>::infinity();
        t_max[a] = std::numeric_limits<double>::infinity();
      }
    }
    std::int64_t budget = std::abs(c1[0] - c[0]) + std::abs(c1[1] - c[1]) + std::abs(c1[2] - c[2]);
    // The cell's index follows the cell (one add per step instead of recomputing it from c).
    const std::int64_t index_step[3] = {step[0], step[1] * nx, step[2] * nx * ny};
    std::int64_t i = index(c[0], c[1], c[2]);
    while (budget-- > 0 && (c[0] != c1[0] || c[1] != c1[1] || c[2] != c1[2])) {
      if (!(flags[static_cast<std::size_t>(i)] & kFree)) {
        flags[static_cast<std::size_t>(i)] |= kFree;
        free_cells.push_back(static_cast<std::uint32_t>(i));
      }
      const int a = (t_max[0] < t_max[1]) ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
      c[a] += step[a];
      i += index_step[a];
      t_max[a] += t_delta[a];
    }
  }
  st.endpoint_voxels = hit_cells.size();

  // Apply: free cells (unless also hit, as OctoMap's computeUpdate does) and hits, sorted in octree
  // (Morton) order and applied in one descent of the tree.
  auto keyOf = [&](std::uint32_t i) {
    const std::int64_t x = i % nx, y = (i / nx) % ny, z = i / (nx * ny);
    return octomap::OcTreeKey(static_cast<octomap::key_type>(x + lo[0]), static_cast<octomap::key_type>(y + lo[1]),
                              static_cast<octomap::key_type>(z + lo[2]));
  };
  auto& codes = impl_->codes;
  codes.clear();
  codes.reserve(free_cells.size() + hit_cells.size());
  for (std::uint32_t i : free_cells)
    if (!(flags[i] & kHit)) codes.push_back(morton(keyOf(i)) << 1);
  st.free_updates = codes.size();
  for (std::uint32_t i : hit_cells) codes.push_back((morton(keyOf(i)) << 1) | 1);
  if (cancelled(cancel)) {
    st.cancelled = true;  // nothing applied to the tree yet
    st.elapsed_ms = watch.elapsedMs();
    return st;
  }
  radixSort(codes, impl_->codes_tmp);
  const float miss = tree.getProbMissLog(), hitv = tree.getProbHitLog();
  if (!codes.empty()) {
    std::size_t first = 0;
    if (tree.getRoot() == nullptr) {
      // The root can only be created through updateNode: apply the first update that way.
      tree.updateNode(unmorton(codes[0] >> 1), (codes[0] & 1) ? hitv : miss, true);
      first = 1;
    }
    applySorted(tree, tree.getRoot(), false, 0, codes.data() + first, codes.data() + codes.size(), miss, hitv);
  }
  st.elapsed_ms = watch.elapsedMs();
  return st;
}

void OccupancyMap::addOccupiedBox(const Vec3& min_m, const Vec3& max_m) {
  octomap::OcTree& tree = *impl_->tree;
  const double res = config_.resolution_m;
  int lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    // Voxels whose centre ((i + 0.5) * res) lies in [min, max].
    lo[a] = static_cast<int>(std::ceil(min_m[a] / res - 0.5 - 1e-9));
    hi[a] = static_cast<int>(std::floor(max_m[a] / res - 0.5 + 1e-9));
  }
  const float occ = tree.getClampingThresMaxLog();
  for (int z = lo[2]; z <= hi[2]; ++z)
    for (int y = lo[1]; y <= hi[1]; ++y)
      for (int x = lo[0]; x <= hi[0]; ++x) {
        const octomap::OcTreeKey k(static_cast<octomap::key_type>(x + kTreeMaxVal),
                                   static_cast<octomap::key_type>(y + kTreeMaxVal),
                                   static_cast<octomap::key_type>(z + kTreeMaxVal));
        tree.setNodeValue(k, occ, true);
      }
  tree.updateInnerOccupancy();
}

bool OccupancyMap::isOccupied(const Vec3& p) const {
  const octomap::OcTreeNode* n = impl_->tree->search(p.x(), p.y(), p.z());
  return n != nullptr && impl_->tree->isNodeOccupied(n);
}

bool OccupancyMap::isKnown(const Vec3& p) const { return impl_->tree->search(p.x(), p.y(), p.z()) != nullptr; }

MapSummary OccupancyMap::summary() const {
  const octomap::OcTree& tree = *impl_->tree;
  MapSummary s;
  s.resolution_m = tree.getResolution();
  s.nodes = tree.size();
  s.memory_bytes = tree.memoryUsage();
  const double res = s.resolution_m;
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  Vec3 olo = lo, ohi = hi;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const double size = it.getSize();
    const auto n_vox = static_cast<std::size_t>(std::llround(std::pow(size / res, 3)));
    const Vec3 c(it.getX(), it.getY(), it.getZ());
    const Vec3 h = Vec3::Constant(size / 2);
    lo = lo.cwiseMin(c - h);
    hi = hi.cwiseMax(c + h);
    if (tree.isNodeOccupied(*it)) {
      ++s.occupied_leaves;
      s.occupied_voxels += n_vox;
      olo = olo.cwiseMin(c - h);
      ohi = ohi.cwiseMax(c + h);
    } else {
      ++s.free_leaves;
      s.free_voxels += n_vox;
    }
  }
  if (s.occupied_leaves + s.free_leaves > 0) {
    s.min_m = lo;
    s.max_m = hi;
  }
  if (s.occupied_leaves > 0) {
    s.occupied_min_m = olo;
    s.occupied_max_m = ohi;
  }
  return s;
}

std::vector<OccupiedLeaf> OccupancyMap::occupiedLeaves() const {
  const octomap::OcTree& tree = *impl_->tree;
  std::vector<OccupiedLeaf> out;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it)
    if (tree.isNodeOccupied(*it)) out.push_back({Vec3(it.getX(), it.getY(), it.getZ()), it.getSize()});
  return out;
}

namespace {
/// OctoMap's binary I/O prints progress (" done.") with fprintf(stderr): silenced around those calls so
/// that a command's stderr carries only its own one-line messages.
class QuietStderr {
 public:
  QuietStderr() {
    std::fflush(stderr);
    saved_ = ::dup(STDERR_FILENO);
    const int null_fd = ::open("/dev/null", O_WRONLY);
    if (null_fd >= 0) {
      ::dup2(null_fd, STDERR_FILENO);
      ::close(null_fd);
    }
  }
  ~QuietStderr() {
    if (saved_ < 0) return;
    std::fflush(stderr);
    ::dup2(saved_, STDERR_FILENO);
    ::close(saved_);
  }
  QuietStderr(const QuietStderr&) = delete;
  QuietStderr& operator=(const QuietStderr&) = delete;

 private:
  int saved_ = -1;
};
}  // namespace

bool OccupancyMap::writeBinaryTo(const std::string& tmp) const {
  std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
  if (!out) return false;
  const QuietStderr quiet;
  // writeBinaryConst: the tree is converted to maximum-likelihood on the fly, without pruning our copy.
  if (!impl_->tree->writeBinaryConst(out)) return false;
  out.flush();
  return static_cast<bool>(out);
}

void OccupancyMap::writeBinary(const std::string& path) const {
  writeAtomicVia(path, [&](const std::string& tmp) { return writeBinaryTo(tmp); });
}

OccupancyMap OccupancyMap::readBinary(const std::string& path, const MapConfig& config) {
  checkInputFile(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open (" + std::strerror(errno) + ")");
  std::string first;
  std::getline(in, first);
  if (first.rfind("# Octomap OcTree binary file", 0) != 0)
    throw IoError(path + ": not an OctoMap binary tree (.bt): first line is not '# Octomap OcTree binary file'");
  in.seekg(0);
  auto tree = std::make_shared<octomap::OcTree>(config.resolution_m);
  const QuietStderr quiet;
  if (!tree->readBinary(in)) throw IoError(path + ": cannot read the OctoMap binary tree (corrupt or truncated)");
  MapConfig c = config;
  c.resolution_m = tree->getResolution();
  OccupancyMap map(c);
  applyConfig(*tree, c);
  map.impl_->tree = std::move(tree);
  return map;
}

std::vector<Vec3> excludePoints(const std::vector<Vec3>& points, const ExclusionRegions& regions,
                                std::size_t* removed) {
  std::vector<Vec3> out;
  out.reserve(points.size());
  std::size_t n_removed = 0;
  const double m = regions.margin_m;
  // A bounding sphere per region (grown regions lie inside it): a point outside every one needs no exact
  // test, which most points of a capture are. Padded so rounding can never skip a point the exact test drops.
  struct Bound {
    Vec3 center;
    double radius_sq;
  };
  std::vector<Bound> box_bounds, capsule_bounds;
  for (const Box& b : regions.boxes) {
    const double r = b.half_extents.norm() + m + 1e-9;
    box_bounds.push_back({b.T_torso_box.translation(), r * r});
  }
  for (const Capsule& c : regions.capsules) {
    const double r = 0.5 * (c.b - c.a).norm() + c.radius + m + 1e-9;
    capsule_bounds.push_back({0.5 * (c.a + c.b), r * r});
  }
  for (const Vec3& p : points) {
    bool drop = false;
    for (std::size_t i = 0; i < regions.boxes.size() && !drop; ++i)
      drop = (p - box_bounds[i].center).squaredNorm() <= box_bounds[i].radius_sq &&
             distancePointBox(p, regions.boxes[i]) <= m;
    for (std::size_t i = 0; i < regions.capsules.size() && !drop; ++i) {
      const Capsule& c = regions.capsules[i];
      drop = (p - capsule_bounds[i].center).squaredNorm() <= capsule_bounds[i].radius_sq &&
             distancePointSegment(p, c.a, c.b) <= c.radius + m;
    }
    if (drop)
      ++n_removed;
    else
      out.push_back(p);
  }
  if (removed) *removed = n_removed;
  return out;
}

}  // namespace naograsp::mapping
