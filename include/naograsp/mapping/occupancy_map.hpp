#pragma once
/// \file The occupancy map: an OctoMap octree (Hornung et al., "OctoMap: an efficient probabilistic 3D
/// mapping framework based on octrees", Autonomous Robots 2013) built from torso-frame point clouds with a
/// sensor origin, so that the space between the sensor and each hit is ray-cast free. OctoMap types stay in
/// the .cpp files; this header is plain Eigen/STL.

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "naograsp/core/enum_names.hpp"
#include "naograsp/core/progress.hpp"
#include "naograsp/core/types.hpp"
#include "naograsp/mapping/geometry.hpp"

namespace octomap {
class OcTree;
}  // namespace octomap

namespace naograsp::mapping {

/// How a scan is put into the octree. OctoMap's own defaults are in brackets.
struct MapConfig {
  double resolution_m = 0.01;        ///< Leaf size (m), > 0.
  double max_range_m = 3.0;          ///< Rays longer than this are cut here and mark no hit; <= 0: no limit.
  double prob_hit = 0.7;             ///< Occupancy probability of a hit, in (0.5, 1) [0.7].
  double prob_miss = 0.4;            ///< Occupancy probability of a pass-through, in (0, 0.5) [0.4].
  double clamp_min = 0.1192;         ///< Lower clamping probability, in (0, 1) [0.1192].
  double clamp_max = 0.971;          ///< Upper clamping probability, in (clamp_min, 1) [0.971].
  double occupancy_threshold = 0.5;  ///< A voxel is occupied at or above this probability, in (0, 1) [0.5].
  double exclude_margin_m = 0.02;    ///< Margin added to exclusion regions (target box, own-arm capsules), [0, 0.05].

  /// Throws ConfigError "<source>: <field> = <value> (<rule>)" for the first bad field.
  void validate(const std::string& source = "map config") const;
};

/// Loads a MapConfig from YAML (keys as the field names; unknown keys rejected; missing keys keep defaults).
/// Throws IoError if unreadable, ConfigError for a bad key or value.
MapConfig loadMapConfig(const std::string& path);
/// The config as YAML that loadMapConfig reads back to the same values (17 significant digits).
std::string toYaml(const MapConfig& config);

/// Ray-casting method for insertScan.
enum class InsertMethod {
  /// Ours: end points deduplicated per voxel, each ray cast once to its voxel centre through a dense
  /// scratch grid that deduplicates free cells without hashing, then lazy node updates and one pass over
  /// the inner nodes. Same cell sets as OctoMap's discretized insert.
  kFast,
  /// OctoMap's stock `insertPointCloud(cloud, origin, max_range, lazy = false, discretize = false)`.
  kStock,
};
inline constexpr EnumName<InsertMethod> kInsertMethodNames[] = {{InsertMethod::kFast, "fast"}, {InsertMethod::kStock, "stock"}};
constexpr const auto& enumNames(InsertMethod) { return kInsertMethodNames; }

/// Statistics of one insertScan call.
struct InsertStats {
  std::size_t input_points = 0;      ///< Points passed in.
  std::size_t finite_points = 0;     ///< Points with finite coordinates.
  std::size_t endpoint_voxels = 0;   ///< Distinct hit voxels (kFast) or hits (kStock).
  std::size_t free_updates = 0;      ///< Free-cell updates applied (kFast only; 0 for kStock).
  std::size_t scratch_cells = 0;     ///< Cells of the dense scratch grid (kFast only).
  double elapsed_ms = 0.0;           ///< Wall time of the call.
  bool cancelled = false;            ///< `cancel` asked to stop: the map holds part of the scan (discard it).
};

/// Largest number of voxel steps (rays x cells per ray) one insertion may plan: NAOGRASP_MAX_RAY_STEPS if
/// set to a positive integer, else 2e9 (the bundled captures at 1 cm need about 1e8; mapping_bench measures
/// the insertion's steps per second).
double rayStepBudget();

/// Occupied / free leaf counts and bounds of the known space.
struct MapSummary {
  double resolution_m = 0.0;
  std::size_t occupied_leaves = 0;   ///< Leaves at or above the occupancy threshold (pruned leaves count once).
  std::size_t free_leaves = 0;       ///< Leaves below it.
  std::size_t occupied_voxels = 0;   ///< Occupied volume in voxels of resolution_m (pruned leaves expanded).
  std::size_t free_voxels = 0;       ///< Free volume in voxels of resolution_m.
  std::size_t nodes = 0;             ///< Octree nodes, inner included.
  std::size_t memory_bytes = 0;      ///< OctoMap's memory estimate.
  Vec3 min_m = Vec3::Zero();         ///< Bounds of all known (occupied or free) space, torso frame.
  Vec3 max_m = Vec3::Zero();
  Vec3 occupied_min_m = Vec3::Zero();  ///< Bounds of the occupied space (zero when none).
  Vec3 occupied_max_m = Vec3::Zero();
};

/// An occupied leaf: centre (torso frame, m) and edge length (m; a multiple of the resolution when pruned).
struct OccupiedLeaf {
  Vec3 center;
  double size_m;
};

/// The octree occupancy map (torso frame). Setup-then-use: insert scans, then query or hand it to the
/// distance field / FCL checker. Not thread-safe for insertion; const queries may run concurrently.
class OccupancyMap {
 public:
  /// An empty map. Calls config.validate().
  explicit OccupancyMap(const MapConfig& config = MapConfig());
  ~OccupancyMap();
  OccupancyMap(OccupancyMap&&) noexcept;
  OccupancyMap& operator=(OccupancyMap&&) noexcept;

  /// Inserts one scan: `points_torso` are hit points in the torso frame (non-finite ones are skipped),
  /// `sensor_origin_torso` the optical centre. Several scans fuse in the usual log-odds way.
  /// `cancel` is polled every few thousand rays (and while the updates are applied): when it asks to
  /// stop, the call returns at once with `cancelled` set and the map partly updated.
  InsertStats insertScan(const std::vector<Vec3>& points_torso, const Vec3& sensor_origin_torso,
                         InsertMethod method = InsertMethod::kFast, const CancelFn& cancel = {});

  /// What insertScan would do for this scan, known before any of it is done.
  struct InsertEstimate {
    double ray_steps = 0;  ///< Upper bound on the voxel steps cast: the L1 length in voxels of every ray.
    double cells = 0;      ///< Upper bound on the distinct cells touched: min(ray_steps, the rays' bounding box).
    /// Bytes those cells may need while inserting and in the tree (kBytesPerCell each).
    double bytes() const { return cells * kBytesPerCell; }
    static constexpr double kBytesPerCell = 48;  ///< Scratch or hash-set entry, sort keys, octree node.
  };
  InsertEstimate estimateInsert(const std::vector<Vec3>& points_torso, const Vec3& sensor_origin_torso) const;

  /// Marks the voxels of a solid box occupied (hits without rays): used for known geometry in tests and
  /// for adding a known table.
  void addOccupiedBox(const Vec3& min_m, const Vec3& max_m);

  /// True when the voxel containing `p` is known and at or above the occupancy threshold.
  bool isOccupied(const Vec3& p) const;
  /// True when the voxel containing `p` is known (occupied or free).
  bool isKnown(const Vec3& p) const;

  /// Counts and bounds (walks the tree).
  MapSummary summary() const;
  /// All occupied leaves (pruned leaves as one entry of their size).
  std::vector<OccupiedLeaf> occupiedLeaves() const;

  /// Writes OctoMap's binary `.bt` format (what octovis and `binvox2bt` users open), atomically.
  /// Throws IoError naming the path.
  void writeBinary(const std::string& path) const;
  /// The same bytes written to `tmp` as they are, for a caller that flushes and renames it itself (one
  /// file of a PendingFiles set). False if the file cannot be written.
  bool writeBinaryTo(const std::string& tmp) const;
  /// Reads a `.bt` file. Throws IoError "<path>: ..." if missing or not a binary octree.
  static OccupancyMap readBinary(const std::string& path, const MapConfig& config = MapConfig());

  const MapConfig& config() const { return config_; }

  /// The OctoMap tree (declared, not included, here: only src/mapping includes OctoMap), for the
  /// distance field and the FCL adapter.
  const octomap::OcTree* octree() const;
  /// The same, shared (FCL's OcTree keeps it alive).
  std::shared_ptr<const octomap::OcTree> sharedOctree() const;

 private:
  struct Impl;
  MapConfig config_;
  std::unique_ptr<Impl> impl_;
};

/// Points to leave out of the obstacle map: the grasp target and the robot's own arm. Each region is grown
/// by `margin_m`.
struct ExclusionRegions {
  std::vector<Box> boxes;          ///< E.g. the target's box from perception.
  std::vector<Capsule> capsules;   ///< E.g. the arm's capsules at the capture's joint state.
  double margin_m = 0.0;
};

/// The points of `points` outside every region (order kept). `removed`, if given, receives the count.
std::vector<Vec3> excludePoints(const std::vector<Vec3>& points, const ExclusionRegions& regions,
                                std::size_t* removed = nullptr);

}  // namespace naograsp::mapping
