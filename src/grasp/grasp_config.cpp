#include "naograsp/grasp/grasp_config.hpp"

#include <filesystem>

#include <sstream>

#include "naograsp/core/config_table.hpp"
#include "naograsp/core/validate.hpp"
#include "naograsp/core/yaml_util.hpp"

namespace naograsp::grasp {

const char* toString(PlanningSpace s) { return enumName(s); }

JointVector defaultStartJoints(kinematics::Side side) {
  // grasp/grasp.yaml's start_joints_deg [20, -60, 0, 50] (right arm; the left mirrors roll and yaw).
  JointVector q(4);
  q << degToRad(20.0), degToRad(-60.0), degToRad(0.0), degToRad(50.0);
  if (side == kinematics::Side::kLeft) {
    q[1] = -q[1];
    q[2] = -q[2];
    q[3] = -q[3];
  }
  return q;
}

const char* toString(GraspMode m) { return enumName(m); }

namespace {

using config::Fields;

const Fields<GraspChoiceConfig>& graspChoiceFields() {
  using G = GraspChoiceConfig;
  static const auto t =
      Fields<G>()
          .field("mode", &G::mode)
          .range("payload_kg", &G::payload_kg, 0, 2)
          .custom(
              "approach_cone_deg",  // stored in radians
              [](YamlMap& m, const std::string& key, G& g) {
                double deg = 0;
                if (m.get(key, deg)) g.approach_cone_rad = degToRad(deg);
              },
              [](const G& g, std::string& text) {
                text = config::yamlText(radToDeg(g.approach_cone_rad));
                return true;
              },
              [](const G& g, const std::string& source, const std::string& key) {
                const double deg = radToDeg(g.approach_cone_rad);
                checkField(source, key, inRange(deg, 1, 90), deg, "must be in [1, 90]");
              })
          .range("azimuths", &G::azimuths, 1, 64)
          .range("heights", &G::heights, 1, 16)
          .range("max_attempts", &G::max_attempts, 1, 100);
  return t;
}
// Steps and resolutions: sane ranges, which also bound the work per edge (edgePieces never overflows for
// spans within the arm's reach and joint ranges).
const Fields<GraspPlannerConfig>& plannerFields() {
  using P = GraspPlannerConfig;
  static const auto t =
      Fields<P>()
          .field("name", &P::kind)
          .field("space", &P::space)
          .range("step_m", &P::step_m, 0.001, 0.5)
          .range("step_rad", &P::step_rad, 0.001, 3.2)
          .range("goal_radius_m", &P::goal_radius_m, 0, 0.05)
          .range("goal_radius_rad", &P::goal_radius_rad, 0, 0.5)
          .range("resolution_m", &P::resolution_m, 0.0005, 0.05)
          .range("max_joint_jump_rad", &P::max_joint_jump_rad, 0.001, 3.2)
          .field("stop_at_first", &P::stop_at_first)
          .rule("iterations", &P::iterations, config::rule([](double v) { return v >= 1 && v <= 1e8; }, "must be in [1, 1e8]"))
          .range("time_s", &P::time_s, 0.001, 86400)
          .field("seed", &P::seed);
  return t;
}
const Fields<TrajectoryConfig>& trajectoryFields() {
  using T = TrajectoryConfig;
  static const auto t =
      Fields<T>()
          .rule("velocity_fraction", &T::velocity_fraction,
                config::rule([](double v) { return v > 0 && v <= 2.0 / 3.0; },
                             "must be in (0, 2/3]: NAOqi's interpolation may peak at 1.5 x the linear speed"))
          .range("keyframe_spacing_m", &T::keyframe_spacing_m, 0.001, 0.1)
          .range("min_segment_s", &T::min_segment_s, 0.01, 10)
          .range("hand_close_s", &T::hand_close_s, 0.1, 10)
          .range("hand_open_s", &T::hand_open_s, 0.1, 10);
  return t;
}
const Fields<CheckConfig>& checkFields() {
  static const auto t = Fields<CheckConfig>()
                            .range("resolution_rad", &CheckConfig::resolution_rad, 0.001, 0.1)
                            .range("final_tolerance_m", &CheckConfig::final_tolerance_m, 1e-6, 0.05);
  return t;
}
// The top-level keys that are plain values (toYaml writes them in this order, after `approach`).
const Fields<GraspConfig>& topFields() {
  using C = GraspConfig;
  static const auto t = Fields<C>()
                            .field("grasp_offset_m", &C::grasp_offset_m)
                            .range("lift_height_m", &C::lift_height_m, 0, 0.3)
                            .field("place_m", &C::place_m)
                            .field("place_on_table", &C::place_on_table)
                            .range("place_clearance_m", &C::place_clearance_m, 0, 0.05)
                            .range("reach_voxel_m", &C::reach_voxel_m, 0.005, 0.05);
  return t;
}
const config::Sections<GraspConfig>& sections() {
  static const auto t = config::Sections<GraspConfig>()
                            .section("grasp", &GraspConfig::grasp, graspChoiceFields())
                            .section("planner", &GraspConfig::planner, plannerFields())
                            .section("trajectory", &GraspConfig::trajectory, trajectoryFields())
                            .section("check", &GraspConfig::check, checkFields());
  return t;
}

}  // namespace

GraspConfig defaultGraspConfig(kinematics::Side side) {
  // Every value here is the one grasp/grasp.yaml and grasp/collision.yaml give (grasp_test compares them).
  GraspConfig c;
  c.source = "defaults";
  c.side = side;
  c.start_joints = defaultStartJoints(side);
  c.perception.color.mode = perception::ColorMode::kRange;
  c.perception.color.range = perception::HsvRange{0, 10, 100, 255, 50, 255};
  c.map.exclude_margin_m = 0.015;
  c.collision = mapping::defaultArmCollisionConfig(side);
  c.collision.hand_extension_m = 0.01;
  c.collision.safety_margin_m = 0.005;
  c.collision.motion_resolution_rad = 0.01;
  if (side == kinematics::Side::kLeft) c.place_m.y() = -c.place_m.y();
  return c;
}

void GraspConfig::validate(const std::string& source_override) const {
  const std::string& source = source_override.empty() ? this->source : source_override;
  auto fail = [&](const std::string& key, double v, const std::string& rule) { checkField(source, key, false, v, rule); };
  auto range = [&](const std::string& key, double v, double lo, double hi) {
    checkField(source, key, inRange(v, lo, hi), v, "must be in [" + fmtNumber(lo) + ", " + fmtNumber(hi) + "]");
  };
  const auto arm = kinematics::ArmModel::nao(side, 4);
  if (start_joints.size() != arm.dof())
    throw ConfigError(source + ": start_joints_deg has " + std::to_string(start_joints.size()) + " values (expected " +
                      std::to_string(arm.dof()) + ")");
  if (!arm.withinLimits(start_joints, 1e-9)) {
    for (int i = 0; i < arm.dof(); ++i)
      if (!(start_joints[i] >= arm.lowerLimits()[i] - 1e-9 && start_joints[i] <= arm.upperLimits()[i] + 1e-9))
        throw ConfigError(source + ": start_joints_deg[" + std::to_string(i) + "] = " +
                          fmtNumber(radToDeg(start_joints[i])) + " (outside the " + arm.jointNames()[i] + " limits " +
                          fmtNumber(radToDeg(arm.lowerLimits()[i])) + ".." + fmtNumber(radToDeg(arm.upperLimits()[i])) +
                          " deg)");
  }
  if (std::abs(approach_direction.norm() - 1.0) > 1e-9) fail("approach.direction norm", approach_direction.norm(), "must be 1");
  if (!grasp_offset_m.allFinite()) fail("grasp_offset_m", grasp_offset_m.norm(), "must be finite");
  if (!place_m.allFinite()) fail("place_m", place_m.norm(), "must be finite");
  range("approach.distance_m", approach_distance_m, 0, 0.3);
  topFields().check(*this, source);
  sections().check(*this, source);
  const auto& p = planner;
  {
    // A sampled hand edge longer than resolution_m is cut into pieces of at least resolution_m / 2. For a
    // joint change dq the hand point moves at most sum_i lever_i |dq_i| <= lever_sum max|dq| (each lever is
    // bounded by the distance from its joint to the hand point), so every piece needs a jump of at least
    // resolution_m / (2 lever_sum): with a smaller limit no such edge could pass and every run would end
    // "no path" (exit 3) instead of naming the setting.
    const double lever_sum = 2.0 * arm.maxReach() + 2.0 * arm.handOffsetFromElbow().norm();
    const double min_jump = p.resolution_m / (2.0 * lever_sum);
    checkField(source, "planner.max_joint_jump_rad", p.max_joint_jump_rad >= min_jump, p.max_joint_jump_rad,
               "must be >= " + fmtNumber(min_jump) + " rad with planner.resolution_m = " + fmtNumber(p.resolution_m) +
                   " m: a hand step of half that moves some joint at least this much, so no hand edge could pass");
  }
  perception.validate(perception_source);
  map.validate(map_source);
  collision.validate(collision_source);
}

namespace {

Vec3 readVec3(YamlMap& m, const std::string& key, const Vec3& def) {
  std::array<double, 3> a{def.x(), def.y(), def.z()};
  m.get(key, a);
  return Vec3(a[0], a[1], a[2]);
}

std::string resolve(const std::string& base_file, const std::string& rel) {
  namespace fs = std::filesystem;
  const fs::path p(rel);
  if (p.is_absolute()) return rel;
  return (fs::path(base_file).parent_path() / p).lexically_normal().string();
}

}  // namespace

GraspConfig loadGraspConfig(const std::string& path) {
  const YAML::Node root = loadYamlFile(path);
  YamlMap m(root, path);
  std::string arm = "right";
  m.get("arm", arm);
  GraspConfig c = defaultGraspConfig(kinematics::parseSide(arm, path + ": arm"));
  c.source = path;
  std::vector<double> start_deg;
  if (m.get("start_joints_deg", start_deg)) {
    c.start_joints.resize(static_cast<Eigen::Index>(start_deg.size()));
    for (std::size_t i = 0; i < start_deg.size() && i < 7; ++i) c.start_joints[i] = degToRad(start_deg[i]);
    if (start_deg.size() > 7) m.fail("start_joints_deg", "has " + std::to_string(start_deg.size()) + " values (expected 4)");
  }
  std::string sub;
  if (m.get("perception_config", sub)) {
    c.perception_source = resolve(path, sub);
    c.perception = perception::loadPerceptionConfig(c.perception_source);
  }
  if (m.get("map_config", sub)) {
    c.map_source = resolve(path, sub);
    c.map = mapping::loadMapConfig(c.map_source);
  }
  if (m.get("collision_config", sub)) {
    c.collision_source = resolve(path, sub);
    c.collision = mapping::loadArmCollisionConfig(c.collision_source, c.side);
  }
  std::string hsv;
  if (m.get("target_hsv", hsv)) {
    c.perception.color.mode = perception::ColorMode::kRange;
    c.perception.color.range = perception::parseHsvRange(hsv, path + ": target_hsv");
  }
  if (m.has("approach")) {
    YamlMap a = m.map("approach");
    Vec3 d = readVec3(a, "direction", c.approach_direction);
    if (!(d.norm() > 1e-9)) a.fail("direction", "must not be zero");
    c.approach_direction = d.normalized();
    a.get("distance_m", c.approach_distance_m);
    a.finish();
  }
  topFields().read(m, c);
  sections().read(m, c);
  if (m.get("exclude_margin_m", c.map.exclude_margin_m)) c.map_source = path + " (exclude_margin_m)";
  m.finish();
  c.validate();
  return c;
}

GraspConfigFiles toYaml(const GraspConfig& c, const std::string& perception_name, const std::string& map_name,
                        const std::string& collision_name) {
  std::ostringstream s;
  s.precision(17);
  auto v3 = [](const Vec3& v) {
    std::ostringstream t;
    t.precision(17);
    t << '[' << v.x() << ", " << v.y() << ", " << v.z() << ']';
    return t.str();
  };
  s << "# The effective configuration of a naograsp grasp run: naograsp grasp CAPTURE --config this-file\n";
  s << "arm: " << kinematics::toString(c.side) << "\nstart_joints_deg: [";
  for (Eigen::Index i = 0; i < c.start_joints.size(); ++i) s << (i ? ", " : "") << radToDeg(c.start_joints[i]);
  s << "]\nperception_config: " << perception_name << "\nmap_config: " << map_name
    << "\ncollision_config: " << collision_name << "\napproach: {direction: " << v3(c.approach_direction)
    << ", distance_m: " << c.approach_distance_m << "}\n" << topFields().block(c);
  s << sections().blockYaml(c);
  return {s.str(), perception::toYaml(c.perception), mapping::toYaml(c.map), mapping::toYaml(c.collision)};
}

}  // namespace naograsp::grasp
