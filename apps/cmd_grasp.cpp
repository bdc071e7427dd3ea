// naograsp grasp: the main job. Capture -> target -> torso frame -> map -> planned, IK-converted, timed
// arm trajectory for NAOqi, with a report, a picture and a PLY of the scene. All outputs are computed first
// and then written atomically; a failed run writes nothing.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "app_common.hpp"
#include "app_rehearse.hpp"
#include "naograsp/core/output_set.hpp"
#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/validate.hpp"
#include "naograsp/grasp/hand_model.hpp"
#include "naograsp/grasp/ros_trajectory.hpp"
#include "naograsp/kinematics/dynamics.hpp"
#include "naograsp/core/ply.hpp"
#include "naograsp/workflow/grasp_run.hpp"
#include "naograsp/workflow/scene_export.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/perception/pcd_io.hpp"

namespace naograsp::app {
namespace {

using nlohmann::json;

struct GraspOptions {
  std::string capture, calib, config, out;
  std::vector<double> joints_deg, capture_joints_deg;
  bool json = false, allow_rejected_calib = false;
  bool rehearse = false;   ///< --rehearse: the physics rehearsal of the written run (naograsp rehearse OUT)
  int seed = -1;
  std::string grasp_mode;  ///< --grasp: overrides the config's grasp.mode
};

std::string fmtJointsDeg(const JointVector& q) {
  std::string s = "[";
  for (Eigen::Index i = 0; i < q.size(); ++i) s += (i ? ", " : "") + fmtNumber(std::round(radToDeg(q[i]) * 100) / 100);
  return s + "]";
}

json boxJson(const mapping::Box& b) {
  return {{"center_m", toJson(Vec3(b.T_torso_box.translation()))},
          {"axes", toJsonRowMajor(b.T_torso_box.linear())},
          {"size_m", toJson(Vec3(2.0 * b.half_extents))}};
}

json reportJson(const GraspOptions& o, const grasp::GraspConfig& c, const workflow::GraspRun& r,
               const calibration::UsableCalibration& calib, const workflow::RobotState& current) {
  json j;
  j["inputs"] = {{"capture", o.capture}, {"calib", o.calib}, {"config", o.config.empty() ? "defaults" : o.config},
                 {"effective_config", "config.yaml"}};
  j["calibration"] = calibrationJson(calib);
  json cur = {{"arm_deg", json::array()}, {"assumed", r.current_joints_assumed}, {"wrist_yaw_assumed", r.wrist_yaw_assumed}};
  for (Eigen::Index i = 0; i < r.start_joints.size(); ++i) cur["arm_deg"].push_back(radToDeg(r.start_joints[i]));
  cur["source"] = r.current_joints_assumed
                      ? "assumed: no --joints-deg given, the arm is taken to be at start_joints_deg (capture time)"
                      : "--joints-deg";
  cur["wrist_yaw_deg"] = current.wrist_yaw_rad ? json(radToDeg(*current.wrist_yaw_rad)) : json(nullptr);
  if (r.wrist_yaw_assumed)
    cur["wrist_note"] = "wrist yaw unknown: its first keyframe allows a full-range move, the arm waits for it";
  j["current_joints"] = cur;
  json cap = {{"joints_deg", json::array()}, {"source", r.capture_pose_source}};
  for (Eigen::Index i = 0; i < c.start_joints.size(); ++i) cap["joints_deg"].push_back(radToDeg(c.start_joints[i]));
  cap["arm_in_capture"] = {{"seen", r.arm_evidence.confirmed}, {"evidence", r.arm_evidence.summary},
                           {"points_left_out", r.excluded_arm}, {"points_kept", r.arm_points_kept}};
  j["capture_pose"] = cap;
  j["first_move"] = {{"time_s", r.first_move_s}, {"checked", r.first_move_checked},
                     {"note", r.first_move_checked
                                  ? "from the given --joints-deg, checked like every other motion"
                                  : "current joints unknown (no --joints-deg): the first key's time allows a move "
                                    "from any pose within the limits at velocity_fraction; the path of that move "
                                    "is not collision-checked"}};
  j["table"] = {{"normal", toJson(r.table.normal)}, {"offset_m", r.table.offset},
                {"tilt_deg", radToDeg(r.table.tilt_rad)}, {"inliers", r.table.inliers},
                {"solid", boxJson(r.table.box)},
                {"note", "the table top is an obstacle whatever the map holds"}};
  {
    json g = {{"mode", grasp::toString(c.grasp.mode)}};
    if (c.grasp.mode == grasp::GraspMode::kCandidates) {
      const auto& sh = r.shape;
      g["shape"] = {{"model", enumName(sh.model)},
                    {"center_m", toJson(sh.center())}, {"size_m", toJson(sh.size_m)}, {"reason", sh.reason}};
      json list = json::array();
      for (std::size_t i = 0; i < r.candidates.size(); ++i) {
        const auto& k = r.candidates[i];
        list.push_back({{"index", k.index}, {"kind", grasp::toString(k.kind)},
                        {"azimuth_deg", radToDeg(k.azimuth_rad)}, {"height_m", k.height_m}, {"width_m", k.width_m},
                        {"grasp_point_m", toJson(k.grasp_point)}, {"contact_point_m", toJson(k.contact_point)},
                        {"approach", toJson(k.approach)}, {"closing_axis", toJson(k.closing_axis)},
                        {"pregrasp_m", toJson(k.pregrasp)}, {"pregrasp_from_above", k.from_above},
                        {"deeper_m", k.deeper_m}, {"approach_holds_elbow_yaw", k.hold_elbow_yaw},
                        {"lift_m", toJson(k.lift)}, {"approach_error_deg", radToDeg(k.approach_error_rad)},
                        {"feasible", k.feasible}, {"planned", k.planned}, {"score", k.score},
                        {"verdict", int(i) == r.chosen ? "chosen" : (k.reason.empty() ? "not tried" : "rejected")},
                        {"reason", k.reason}});
      }
      g["candidates"] = list;
      if (r.chosen >= 0) {
        const auto& k = r.candidates[std::size_t(r.chosen)];
        const auto hand = grasp::HandModel::nao(c.side);
        const auto h = hand.closingFor(k.width_m);
        g["chosen"] = {{"index", k.index}, {"kind", grasp::toString(k.kind)}, {"width_m", k.width_m},
                       {"hand_value_at_contact", h ? json(*h) : json(nullptr)}, {"hand_value_commanded", 0.0},
                       {"hand_usable_opening_m", hand.maxUsableOpening()},
                       {"note", "the hand is commanded closed (0); its fingers stop on the object at "
                                "hand_value_at_contact (nao_V50.urdf hand model)"}};
      }
    }
    j["grasp"] = g;
  }
  if (r.torque_checked) {
    json t = {{"payload_kg", c.grasp.payload_kg}, {"joints", json::array()}};
    const auto arm = kinematics::ArmModel::nao(c.side, 4);
    const auto ratings = kinematics::motorRatings(arm);
    for (Eigen::Index i = 0; i < r.torque.peak_abs_torque_Nm.size(); ++i)
      t["joints"].push_back({{"name", arm.jointNames()[std::size_t(i)]},
                             {"peak_Nm", r.torque.peak_abs_torque_Nm[i]}, {"peak_time_s", r.torque.peak_time_s[i]},
                             {"effort_limit_Nm", r.torque.effort_limit_Nm[i]},
                             {"nominal_Nm", r.torque.nominal_torque_Nm[i]},
                             {"time_above_nominal_s", r.torque.time_above_nominal_s[i]}});
    t["note"] = "static gravity torque while the object is carried (own recursive Newton-Euler, nao_V50.urdf "
                "masses); refused above the URDF effort. Nominal torques: " +
                (ratings.empty() ? std::string("none") : ratings.front().source);
    j["payload_torque"] = t;
  }
  j["held_object"] = {{"attached_at", "p2"}, {"released_at", "p4"},
                      {"box_hand_frame", {{"center_m", toJson(Vec3(r.held.T_hand_object.translation()))},
                                          {"axes", toJsonRowMajor(r.held.T_hand_object.linear())},
                                          {"size_m", toJson(Vec3(2.0 * r.held.half_extents))}}}};
  j["seed"] = c.planner.seed;
  j["arm"] = kinematics::toString(c.side);
  j["planner"] = {{"name", planning::toString(c.planner.kind)}, {"space", grasp::toString(c.planner.space)},
                  {"iterations", c.planner.iterations}, {"time_s", c.planner.time_s}};
  j["target"] = {{"center_camera_m", toJson(r.target_center_camera)},
                 {"center_torso_m", toJson(r.target_center_torso)},
                 {"centroid_torso_m", toJson(r.target_centroid_torso)},
                 {"points", r.perception.target.indices.size()},
                 {"box_torso", boxJson(r.target_box_torso)}};
  const auto ms = r.map->summary();
  j["map"] = {{"resolution_m", ms.resolution_m}, {"points_inserted", r.map_points},
              {"points_excluded", r.excluded_points}, {"points_excluded_target", r.excluded_target},
              {"points_excluded_arm", r.excluded_arm}, {"points_table_solid", r.table_points},
              {"above_table_points", r.above_table_points},
              {"above_table_occupied", r.above_table_occupied}, {"occupied_voxels", ms.occupied_voxels},
              {"free_voxels", ms.free_voxels}};
  j["reach_distance_m"] = r.reach_distance_m;
  json wps = json::array();
  for (const auto& w : r.waypoints) wps.push_back({{"label", w.label}, {"position_m", toJson(w.position)}});
  j["waypoints"] = wps;
  json segs = json::array();
  for (const auto& s : r.segments) {
    json sj = {{"from", s.from}, {"to", s.to}, {"straight_free", s.straight_free}, {"planned", s.planned},
               {"hand_path_points", s.hand_path.size()}, {"length_m", s.length_m}, {"time_ms", s.time_ms}};
    if (s.planned)
      sj["plan"] = {{"planner", s.planner}, {"status", toString(s.plan.status)}, {"iterations", s.plan.iterations},
                    {"nodes", s.plan.nodes}, {"state_checks", s.plan.state_checks},
                    {"motion_checks", s.plan.motion_checks}, {"time_s", s.plan.time_s},
                    {"first_solution_time_s", s.plan.first_solution_time_s},
                    {"first_solution_cost", s.plan.first_solution_cost}, {"cost", s.plan.cost}};
    segs.push_back(sj);
  }
  j["segments"] = segs;
  j["trajectory"] = {{"keyframes", r.trajectory.size()}, {"duration_s", r.trajectory.duration()},
                     {"velocity_fraction", c.trajectory.velocity_fraction},
                     {"joints", {r.trajectory.wrist_name, r.trajectory.hand_name}},
                     {"ros_joint_trajectory", "joint_trajectory.yaml"},
                     {"sent_motion", "monotone cubic through the keyframes (angleInterpolationBezier control points in "
                                     "trajectory.json; at most 1.5 x the straight speed, no overshoot)"}};
  j["checks"] = {{"within_limits", r.check.within_limits}, {"within_velocity", r.check.within_velocity},
                 {"collision_free", r.check.collision_free}, {"max_velocity_ratio", r.check.max_velocity_ratio},
                 {"max_sent_velocity_ratio", r.check.max_sent_velocity_ratio},
                 {"sent_motion_checked", r.check.sent_motion_checked},
                 {"max_check_spacing_rad", r.check.max_check_spacing_rad}, {"resolution_rad", c.check.resolution_rad},
                 {"exact_checks", r.check.exact_checks}, {"held_object_checked", r.held.attached},
                 {"final_hand_error_m", r.final_hand_error_m},
                 {"final_tolerance_m", c.check.final_tolerance_m}, {"passed", r.check.ok()}};
  json timing = json::object();
  for (const auto& s : r.timing) timing[s.stage] = s.ms;
  j["timing_ms"] = timing;
  j["total_ms"] = r.total_ms;
  j["status"] = "ok";
  return j;
}

// ---- picture: top (x-y) and side (x-z) views --------------------------------------------------------
struct View {
  int axis_u, axis_v;  // torso axes drawn right and up
  double u0, u1, v0, v1;
  cv::Rect rect;
  cv::Point px(const Vec3& p) const {
    const double fu = (p[axis_u] - u0) / (u1 - u0), fv = (p[axis_v] - v0) / (v1 - v0);
    return {rect.x + static_cast<int>(fu * rect.width), rect.y + rect.height - static_cast<int>(fv * rect.height)};
  }
  int pxU(double u) const { return rect.x + static_cast<int>((u - u0) / (u1 - u0) * rect.width); }
  int pxV(double v) const { return rect.y + rect.height - static_cast<int>((v - v0) / (v1 - v0) * rect.height); }
};

const cv::Scalar kTableSolid(228, 228, 228);
const cv::Scalar kChosen(20, 20, 20), kCandidateFeasible(120, 120, 120), kCandidateRejected(200, 200, 200);
const cv::Scalar kBlack(0, 0, 0), kTarget(60, 60, 220), kArm(90, 170, 90), kShoulder(0, 100, 0), kTorso(150, 90, 40),
    kStraight(0, 140, 255);
const cv::Scalar kSegColour[] = {{200, 60, 0}, {160, 0, 160}, {0, 120, 200}, {0, 160, 0}};
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

void text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.42) {
  cv::putText(img, s, at, kFont, scale, kBlack, 1, cv::LINE_AA);
}

/// Metric ticks every 5 cm on the bottom and left edges (labels in m, torso frame) and the axis names.
void drawTicks(cv::Mat& img, const View& v, const std::string& u_name, const std::string& v_name) {
  auto ticks = [](double a, double b) {
    std::vector<double> t;
    const double lo = std::min(a, b), hi = std::max(a, b);
    for (double x = std::ceil(lo / 0.05 - 1e-9) * 0.05; x <= hi + 1e-9; x += 0.05) t.push_back(std::abs(x) < 1e-9 ? 0.0 : x);
    return t;
  };
  char buf[32];
  for (double u : ticks(v.u0, v.u1)) {
    const int x = v.pxU(u), y = v.rect.y + v.rect.height;
    const bool major = std::abs(std::remainder(u, 0.1)) < 1e-6;
    cv::line(img, {x, y}, {x, y + (major ? 7 : 4)}, kBlack, 1);
    if (!major) continue;
    std::snprintf(buf, sizeof buf, "%.1f", u);
    int base = 0;
    const cv::Size sz = cv::getTextSize(buf, kFont, 0.38, 1, &base);
    cv::putText(img, buf, {x - sz.width / 2, y + 8 + sz.height}, kFont, 0.38, kBlack, 1, cv::LINE_AA);
  }
  for (double w : ticks(v.v0, v.v1)) {
    const int x = v.rect.x, y = v.pxV(w);
    const bool major = std::abs(std::remainder(w, 0.1)) < 1e-6;
    cv::line(img, {x - (major ? 7 : 4), y}, {x, y}, kBlack, 1);
    if (!major) continue;
    std::snprintf(buf, sizeof buf, "%.1f", w);
    int base = 0;
    const cv::Size sz = cv::getTextSize(buf, kFont, 0.38, 1, &base);
    cv::putText(img, buf, {x - 9 - sz.width, y + sz.height / 2}, kFont, 0.38, kBlack, 1, cv::LINE_AA);
  }
  int base = 0;
  const cv::Size su = cv::getTextSize(u_name, kFont, 0.42, 1, &base);
  text(img, u_name, {v.rect.x + v.rect.width - su.width, v.rect.y + v.rect.height + 34});
  text(img, v_name, {v.rect.x - 52, v.rect.y + 14});
}

/// Places text labels next to their points so that no two labels (and no label and another point) overlap:
/// the first free spot among 8 directions at growing distances; a white box keeps each readable.
class LabelPlacer {
 public:
  explicit LabelPlacer(cv::Rect bounds) : bounds_(bounds) {}
  void avoidPoint(cv::Point p) { taken_.emplace_back(p.x - 4, p.y - 4, 9, 9); }
  void place(cv::Mat& img, const std::string& s, cv::Point at) {
    int base = 0;
    const cv::Size sz = cv::getTextSize(s, kFont, 0.42, 1, &base);
    const int w = sz.width + 4, h = sz.height + base + 3;
    cv::Rect best(at.x + 6, at.y - h - 4, w, h);
    bool found = false;
    for (int r = 6; r <= 60 && !found; r += 9) {
      const cv::Point offs[] = {{r, -h - r / 2}, {r, r / 2}, {-w - r, -h - r / 2}, {-w - r, r / 2},
                                {-w / 2, -h - r},  {-w / 2, r}, {r, -h / 2},       {-w - r, -h / 2}};
      for (const cv::Point& o : offs) {
        const cv::Rect c(at.x + o.x, at.y + o.y, w, h);
        if ((c & bounds_) != c) continue;
        bool clash = false;
        for (const cv::Rect& t : taken_) clash = clash || (c & t).area() > 0;
        if (!clash) {
          best = c;
          found = true;
          break;
        }
      }
    }
    taken_.push_back(best);
    cv::rectangle(img, best, cv::Scalar(255, 255, 255), cv::FILLED);
    cv::line(img, at, {std::clamp(at.x, best.x, best.x + best.width), std::clamp(at.y, best.y, best.y + best.height)},
             cv::Scalar(120, 120, 120), 1, cv::LINE_AA);
    cv::putText(img, s, {best.x + 2, best.y + sz.height + 1}, kFont, 0.42, kBlack, 1, cv::LINE_AA);
  }

 private:
  cv::Rect bounds_;
  std::vector<cv::Rect> taken_;
};

void drawBoxOutline(cv::Mat& img, const View& v, const mapping::Box& box, const cv::Scalar& colour, bool fill) {
  std::vector<cv::Point> corners, hull;
  for (const Vec3& c : mapping::boxCorners(box)) corners.push_back(v.px(c));
  cv::convexHull(corners, hull);
  if (fill) cv::fillConvexPoly(img, hull, colour, cv::LINE_AA);
  else cv::polylines(img, hull, true, colour, 2, cv::LINE_AA);
}

void dashed(cv::Mat& img, const View& v, const Vec3& a, const Vec3& b, const cv::Scalar& colour) {
  for (int k = 0; k < 20; k += 2)
    cv::line(img, v.px(a + (b - a) * (k / 20.0)), v.px(a + (b - a) * ((k + 1) / 20.0)), colour, 2, cv::LINE_AA);
}

/// The hand link's pose at the grasp (the keyframe labelled p2).
Pose graspHandPose(const grasp::GraspConfig& c, const workflow::GraspRun& r) {
  const auto arm = kinematics::ArmModel::nao(c.side, 4);
  kinematics::ArmData data(arm);
  for (std::size_t k = 0; k < r.trajectory.size(); ++k)
    if (r.trajectory.labels[k] == "p2") {
      kinematics::forwardKinematics(arm, r.trajectory.joints[k], data);
      return data.T_torso_link[static_cast<int>(kinematics::ArmLink::kHand)];
    }
  return Pose::Identity();
}

std::string drawScene(const grasp::GraspConfig& c, const workflow::GraspRun& r) {
  const int W = 540, H = 540, left = 60, gap = 80, top = 34, below = 44, legend_h = 64;
  cv::Mat img(top + H + below + legend_h, left + 2 * W + gap + 20, CV_8UC3, cv::Scalar(255, 255, 255));
  // Top view: x up the page, y to the left (as seen from above, robot facing up). Side view: x right, z up.
  View top_view{1, 0, 0.15, -0.35, -0.12, 0.38, cv::Rect(left, top, W, H)};
  View side_view{0, 2, -0.12, 0.38, -0.20, 0.30, cv::Rect(left + W + gap, top, W, H)};
  const auto arm = kinematics::ArmModel::nao(c.side, 4);
  const double cell = r.map->config().resolution_m;
  const double table_top = workflow::tableTopZ(r);
  for (const View* v : {&top_view, &side_view}) {
    const bool is_top = v == &top_view;
    // The table solid (the fitted plane's extent), under the voxels.
    drawBoxOutline(img, *v, r.table.box, kTableSolid, true);
    // Voxels shaded by the coordinate the view hides (height from above, depth from the side), nearest
    // to the viewer drawn last and darkest; table grey, obstacles brown.
    auto leaves = r.map->occupiedLeaves();
    const int hidden = 3 - v->axis_u - v->axis_v;
    const double sign = hidden == 2 ? 1.0 : -1.0;  // from above: high is near; from the side (-y): low y is near
    std::sort(leaves.begin(), leaves.end(),
              [&](const auto& a, const auto& b) { return sign * a.center[hidden] < sign * b.center[hidden]; });
    double lo = 1e9, hi = -1e9;
    for (const auto& l : leaves) {
      lo = std::min(lo, sign * l.center[hidden]);
      hi = std::max(hi, sign * l.center[hidden]);
    }
    for (const auto& leaf : leaves) {
      const double h = 0.5 * std::max(leaf.size_m, cell);
      const double f = hi > lo ? (sign * leaf.center[hidden] - lo) / (hi - lo) : 0.0;
      const bool obstacle = leaf.center.z() - h > table_top - 1e-9;
      const cv::Scalar colour = obstacle ? cv::Scalar(70 - 40 * f, 120 - 60 * f, 200 - 90 * f)
                                         : cv::Scalar(215 - 110 * f, 215 - 110 * f, 215 - 110 * f);
      const cv::Point a = v->px(leaf.center - Vec3::Constant(h)), b = v->px(leaf.center + Vec3::Constant(h));
      cv::rectangle(img, cv::Rect(cv::Point(std::min(a.x, b.x), std::min(a.y, b.y)),
                                  cv::Point(std::max(a.x, b.x), std::max(a.y, b.y))) & v->rect,
                    colour, cv::FILLED);
    }
    // Robot body: the torso box (outline) and the shoulder.
    drawBoxOutline(img, *v, c.collision.torso, kTorso, false);
    drawBoxOutline(img, *v, r.target_box_torso, kTarget, true);
    // Candidates: the rejected ones faintly (their contact points), the chosen one with its approach (pre-grasp
    // to grasp), its closing axis across the object and the open hand's outline at the grasp.
    for (const auto& k : r.candidates)
      if (r.chosen < 0 || &k != &r.candidates[std::size_t(r.chosen)])
        cv::circle(img, v->px(k.contact_point), 2, k.feasible ? kCandidateFeasible : kCandidateRejected, cv::FILLED,
                   cv::LINE_AA);
    if (r.chosen >= 0) {
      const auto& k = r.candidates[std::size_t(r.chosen)];
      cv::arrowedLine(img, v->px(k.pregrasp), v->px(k.grasp_point), kChosen, 2, cv::LINE_AA, 0, 0.2);
      const Vec3 half = 0.5 * k.width_m * k.closing_axis;
      cv::line(img, v->px(k.contact_point - half), v->px(k.contact_point + half), kChosen, 2, cv::LINE_AA);
      const auto hand = grasp::placed(grasp::HandModel::nao(c.side).approachSolids(), graspHandPose(c, r));
      for (const auto& ph : hand.phalanges) cv::line(img, v->px(ph.a), v->px(ph.b), kChosen, 1, cv::LINE_AA);
      drawBoxOutline(img, *v, hand.palm, kChosen, false);
    }
    // Straight p0 -> p1 for comparison (dashed), arm poses, then the hand path.
    dashed(img, *v, workflow::waypoint(r.waypoints, workflow::WaypointId::kStart).position,
           workflow::waypoint(r.waypoints, workflow::WaypointId::kPreGrasp).position, kStraight);
    kinematics::ArmData data(arm);
    const std::size_t stride = std::max<std::size_t>(1, r.trajectory.size() / 12);
    for (std::size_t k = 0; k < r.trajectory.size(); k += stride) {
      kinematics::forwardKinematics(arm, r.trajectory.joints[k], data);
      const Vec3 sh = arm.shoulderPosition();
      const Vec3 el = data.T_torso_link[1].translation(), wr = data.T_torso_link[2].translation(),
                 ha = data.T_torso_link[3].translation();
      cv::line(img, v->px(sh), v->px(el), kArm, 2, cv::LINE_AA);
      cv::line(img, v->px(el), v->px(wr), kArm, 2, cv::LINE_AA);
      cv::line(img, v->px(wr), v->px(ha), kArm, 2, cv::LINE_AA);
    }
    for (std::size_t s = 0; s < r.segments.size(); ++s) {
      const auto& hp = r.segments[s].hand_path;
      for (std::size_t i = 1; i < hp.size(); ++i) cv::line(img, v->px(hp[i - 1]), v->px(hp[i]), kSegColour[s % 4], 2, cv::LINE_AA);
    }
    cv::circle(img, v->px(arm.shoulderPosition()), 6, kShoulder, cv::FILLED, cv::LINE_AA);
    LabelPlacer labels(v->rect);
    for (const auto& w : r.waypoints) {
      cv::circle(img, v->px(w.position), 4, kBlack, cv::FILLED, cv::LINE_AA);
      labels.avoidPoint(v->px(w.position));
    }
    labels.avoidPoint(v->px(arm.shoulderPosition()));
    for (const auto& w : r.waypoints) labels.place(img, w.label, v->px(w.position));
    labels.place(img, "shoulder", v->px(arm.shoulderPosition()));
    labels.place(img, "torso", v->px(c.collision.torso.T_torso_box.translation()));
    cv::rectangle(img, v->rect, kBlack, 1);
    text(img, is_top ? "top view, from above: x forward (up), y left" : "side view, from the right: x forward, z up",
         {v->rect.x, v->rect.y - 10}, 0.5);
    if (is_top) drawTicks(img, *v, "y (m) <-", "x (m)");
    else drawTicks(img, *v, "x (m) ->", "z (m)");
  }
  // Legend: every colour in the picture.
  int x = left, y = top + H + below + 18;
  auto item = [&](const std::string& label, auto&& swatch) {
    int base = 0;
    const int w = cv::getTextSize(label, kFont, 0.42, 1, &base).width;
    if (x + 26 + w > img.cols - 10) {
      x = left;
      y += 24;
    }
    swatch(cv::Rect(x, y - 10, 20, 12));
    text(img, label, {x + 26, y});
    x += 26 + w + 18;
  };
  auto filled = [&](cv::Scalar col) { return [&img, col](cv::Rect rc) { cv::rectangle(img, rc, col, cv::FILLED); }; };
  auto stroke = [&](cv::Scalar col, bool dash) {
    return [&img, col, dash](cv::Rect rc) {
      const int yy = rc.y + rc.height / 2;
      if (!dash) cv::line(img, {rc.x, yy}, {rc.x + rc.width, yy}, col, 2, cv::LINE_AA);
      else
        for (int k = 0; k < rc.width; k += 6) cv::line(img, {rc.x + k, yy}, {rc.x + std::min(k + 3, rc.width), yy}, col, 2);
    };
  };
  item("table top (fitted plane, a solid)", filled(kTableSolid));
  item("table (map voxels; darker = nearer)", filled(cv::Scalar(160, 160, 160)));
  item("obstacles above the table", filled(cv::Scalar(50, 90, 150)));
  item("target (estimated box)", filled(kTarget));
  if (r.chosen >= 0) {
    item("chosen grasp: approach, closing axis, open hand", stroke(kChosen, false));
    item("other candidates (grey: feasible, light: rejected)",
         [&](cv::Rect rc) { cv::circle(img, {rc.x + 10, rc.y + 6}, 3, kCandidateFeasible, cv::FILLED, cv::LINE_AA); });
  }
  item("torso", [&](cv::Rect rc) { cv::rectangle(img, rc, kTorso, 2); });
  item("shoulder", [&](cv::Rect rc) { cv::circle(img, {rc.x + 10, rc.y + 6}, 6, kShoulder, cv::FILLED, cv::LINE_AA); });
  item("arm poses", stroke(kArm, false));
  item("straight p0-p1", stroke(kStraight, true));
  for (std::size_t s = 0; s < r.segments.size(); ++s)
    item("hand " + r.segments[s].from + "-" + r.segments[s].to + (r.segments[s].planned ? " (planned)" : ""),
         stroke(kSegColour[s % 4], false));
  return pngBytes("scene.png", img);
}

/// The run as a trajectory_msgs/JointTrajectory YAML document (joint_trajectory.yaml), with how to use it.
std::string rosTrajectoryText(const workflow::GraspRun& run) {
  const auto ros = grasp::toRosJointTrajectory(run.trajectory, run.start_joints, "torso");
  std::ostringstream start;
  for (Eigen::Index i = 0; i < run.start_joints.size(); ++i)
    start << (i ? ", " : "") << run.trajectory.joint_names[static_cast<std::size_t>(i)] << " " << run.start_joints[i];
  return grasp::rosJointTrajectoryYaml(
      ros, {"naograsp grasp: the checked grasp run as a trajectory_msgs/msg/JointTrajectory (" +
                std::to_string(ros.points.size()) + " points, " + std::to_string(ros.joint_names.size()) + " joints).",
            "Publish it: ros2 topic pub --once /<controller>/joint_trajectory trajectory_msgs/msg/JointTrajectory "
            "\"$(cat joint_trajectory.yaml)\"",
            "A point at every key time of any joint in trajectory.json (NAOqi's per-joint time lists), each with every",
            "joint's position (rad; the hand 1 open, 0 closed) and velocity (rad/s) of the motion sent to NAOqi: a",
            "controller interpolating cubics through positions and velocities executes that checked motion exactly.",
            "The controller moves from the robot's state to the first point: the run starts with the arm at rest at",
            start.str() + " (rad); before their first keys the wrist yaw and the hand are taken at their first values."});
}

/// Writes the output set into the staging folder: every file computed first, then written atomically,
/// report.json last. The caller commits it once stdout took the results.
json writeOutputs(OutputFolder& folder, const GraspOptions& o, const grasp::GraspConfig& config,
                  const workflow::GraspRun& run, const calibration::UsableCalibration& calib,
                  const workflow::RobotState& current) {
  // Everything is computed before the first file is written.
  const std::string traj_json = grasp::trajectoryToJson(run.trajectory, run.start_joints);
  const std::string traj_csv = grasp::trajectoryToCsv(run.trajectory, run.start_joints);
  const std::string traj_ros = rosTrajectoryText(run);
  const json report = reportJson(o, config, run, calib, current);
  const std::string report_text = jsonText(report);
  const auto png = drawScene(config, run);
  const std::string ply = encodePly(workflow::graspScenePly(config, run), PlyFormat::kAscii);
  const auto cfg = grasp::toYaml(config);
  // Into the staging folder; published whole by commit() (a full disk or a kill leaves the previous set).
  const auto path = [&](const char* name) { return folder.path(name); };
  writeFileAtomic(path("trajectory.json"), traj_json);
  writeFileAtomic(path("trajectory.csv"), traj_csv);
  writeFileAtomic(path("joint_trajectory.yaml"), traj_ros);
  writeFileAtomic(path("scene.png"), png);
  writeFileAtomic(path("scene.ply"), ply);
  // The effective configuration: `naograsp grasp CAPTURE --calib ... --config OUT/config.yaml` repeats the run.
  writeFileAtomic(path("config_perception.yaml"), cfg.perception);
  writeFileAtomic(path("config_map.yaml"), cfg.map);
  writeFileAtomic(path("config_collision.yaml"), cfg.collision);
  writeFileAtomic(path("config.yaml"), cfg.main);
  writeFileAtomic(path("report.json"), report_text);
  return report;
}

/// The robot's current state from --joints-deg (4 arm joints, or 5 with the wrist yaw), checked against the limits.
workflow::RobotState currentState(const GraspOptions& o, const kinematics::ArmModel& arm) {
  workflow::RobotState current;
  if (!o.joints_deg.empty()) {
    requireFinite("--joints-deg", o.joints_deg);
    if (o.joints_deg.size() != 4 && o.joints_deg.size() != 5)
      badOption("--joints-deg", "expected 4 arm joint angles (deg), or 5 with the wrist yaw, got " +
                                    std::to_string(o.joints_deg.size()));
    JointVector q(4);
    for (int i = 0; i < 4; ++i) q[i] = degToRad(o.joints_deg[i]);
    for (int i = 0; i < 4; ++i)
      if (!(q[i] >= arm.lowerLimits()[i] - 1e-9 && q[i] <= arm.upperLimits()[i] + 1e-9))
        badOption("--joints-deg", "value " + std::to_string(i + 1) + " = " + fmtNumber(o.joints_deg[i]) +
                                      " deg is outside the " + arm.jointNames()[i] + " limits " +
                                      fmtNumber(radToDeg(arm.lowerLimits()[i])) + ".." +
                                      fmtNumber(radToDeg(arm.upperLimits()[i])) + " deg");
    current.arm = q;
    if (o.joints_deg.size() == 5) {
      const auto arm5 = kinematics::ArmModel::nao(arm.side(), 5);
      const double w = degToRad(o.joints_deg[4]);
      if (!(w >= arm5.lowerLimits()[4] - 1e-9 && w <= arm5.upperLimits()[4] + 1e-9))
        badOption("--joints-deg", "value 5 (wrist yaw) = " + fmtNumber(o.joints_deg[4]) + " deg is outside its limits");
      current.wrist_yaw_rad = w;
    }
  }
  return current;
}

int runGraspCommand(const GraspOptions& o) {
  if (o.rehearse) requireMujoco("--rehearse: ", "; nothing done");
  grasp::GraspConfig config = o.config.empty() ? grasp::defaultGraspConfig() : grasp::loadGraspConfig(o.config);
  {
    // --out is replaced as a whole: it may hold none of the files read (checked before the capture is loaded).
    std::vector<NamedPath> inputs = {{"capture", o.capture}, {"--calib", o.calib}, {"--config", o.config}};
    for (const auto& [key, source] : {std::pair<const char*, const std::string&>{"perception_config", config.perception_source},
                                      {"map_config", config.map_source}, {"collision_config", config.collision_source}})
      if (!o.config.empty() && source != "defaults") inputs.push_back({"--config (its " + std::string(key) + ")", source});
    requireOutputsSafe(inputs, {}, {{"--out", o.out}});
  }
  const auto arm = kinematics::ArmModel::nao(config.side, 4);
  if (!o.capture_joints_deg.empty()) {
    requireFinite("--capture-joints-deg", o.capture_joints_deg);
    for (int i = 0; i < 4; ++i) config.start_joints[i] = degToRad(o.capture_joints_deg[i]);
    config.validate("option --capture-joints-deg");
  }
  workflow::RobotState current = currentState(o, arm);
  current.calibration_source = o.calib;
  current.capture_pose_source = !o.capture_joints_deg.empty()
                                    ? "--capture-joints-deg"
                                    : "start_joints_deg in " + (o.config.empty() ? std::string("the defaults") : o.config) +
                                          " (no --capture-joints-deg given)";
  if (o.seed >= 0) config.planner.seed = static_cast<std::uint64_t>(o.seed);
  if (!o.grasp_mode.empty() && !tryParseEnum(o.grasp_mode, config.grasp.mode))
    badOption("--grasp", "'" + o.grasp_mode + "' (must be " + enumChoices<grasp::GraspMode>() + ")");
  const auto calib = loadCalibOption(o.calib, o.allow_rejected_calib);
  const auto cloud = perception::loadPcd(o.capture);
  OutputFolder folder(o.out, "grasp");  // refuses a second writer or a foreign folder before the work
  installStopHandlers();
  auto result = workflow::runGrasp(cloud, calib.T_torso_camera, config, current, [] { return g_stop_requested.load(); });
  if (!result.ok()) {
    int code = kExitBadInput;  // not found, unreachable, in collision, refused input: expected failures
    std::string what = result.message();
    switch (result.status()) {
      case Status::kTimeout: code = kExitNoPath; break;
      case Status::kCancelled: code = kExitInterrupted; break;
      case Status::kFailed:
        code = kExitRefused;
        what = "refused, not safe to send: " + what;
        break;
      default: break;
    }
    throw CommandError(code, o.capture + ": " + what + " (nothing written)");
  }
  const auto& run = result.value();
  const json report = writeOutputs(folder, o, config, run, calib, current);
  if (o.json) {
    printJson(report);
  } else {
    std::cout << "target centre (torso): " << run.target_center_torso.transpose() << " m; colour "
              << colourSummary(run.perception, config.perception.color.mode) << "\n";
    std::cout << "capture pose: " << fmtJointsDeg(config.start_joints) << " deg from " << run.capture_pose_source
              << "; own arm: "
              << (run.arm_evidence.confirmed
                      ? "seen in the capture, " + std::to_string(run.excluded_arm) + " points left out of the map"
                  : run.arm_points_kept == 0
                      ? std::string("no capture point inside its solids at that pose, nothing cut out")
                      : "not shown by the capture at that pose (" + run.arm_evidence.summary + "): " +
                            std::to_string(run.arm_points_kept) + " points in its solids kept as obstacles")
              << "\n";
    if (run.current_joints_assumed)
      std::cout << "current joints: unknown (no --joints-deg): planned from the capture pose; the first key at "
                << run.first_move_s << " s allows a move from any pose within the limits, but that move is not "
                << "collision-checked (give --joints-deg to check it)\n";
    if (run.chosen >= 0) {
      const auto& k = run.candidates[std::size_t(run.chosen)];
      int feasible = 0;
      for (const auto& x : run.candidates) feasible += x.feasible;
      std::cout << "grasp: " << grasp::toString(k.kind) << " grasp #" << k.index << " of " << run.candidates.size()
                << " candidates (" << feasible << " the hand and arm can make), closing on "
                << std::lround(k.width_m * 1000) << " mm across the "
                << enumName(run.shape.model) << "\n";
    }
    for (const auto& s : run.segments)
      std::cout << "  " << s.from << " -> " << s.to << ": "
                << (s.planned ? std::string("planned (") + s.planner + ")" : std::string("straight")) << ", "
                << s.length_m << " m, " << s.time_ms << " ms\n";
    std::cout << "trajectory: " << run.trajectory.size() << " keyframes, " << run.trajectory.duration()
              << " s; checks passed (held object carried p2 -> p4); hand at p2 within "
              << fmtNumber(std::round(run.final_hand_error_m * 1e6) / 1e3) << " mm\n"
              << "total " << run.total_ms << " ms; outputs in " << o.out << "/ (trajectory.json, trajectory.csv, "
              << "joint_trajectory.yaml (ROS), "
              << "report.json, config.yaml, scene.png, scene.ply)\n";
  }
  // Published only after stdout took the results: if it cannot, nothing is written.
  requireStdoutWritten();
  folder.commit();
  if (o.rehearse) {
    // The written run replayed in physics, as `naograsp rehearse OUT` does (its verdicts never change the exit
    // status of a run whose checks passed; a rehearsal that cannot run is exit 2, the run stays written).
    rehearseAndWrite(o.out, {}, o.json ? RehearsalPrint::kNothing : RehearsalPrint::kLine, "--rehearse: ",
                     " (the run is written, the rehearsal is not)",
                     "grasp --rehearse: stopped during the simulation; the run is written, the rehearsal is not");
  }
  return kExitOk;
}

}  // namespace

void register_grasp(CLI::App& root) {
  auto opts = std::make_shared<GraspOptions>();
  CLI::App* sub = root.add_subcommand("grasp", "Plan a whole grasp run from a capture: timed joint trajectory for NAOqi");
  sub->add_option("capture", opts->capture, "Capture PCD (Kinect optical frame)")->required();
  sub->add_option("--calib", opts->calib, "Calibration YAML (T_torso_camera)")->required();
  sub->add_option("--config", opts->config, "Grasp config YAML (defaults if omitted)");
  sub->add_option("--joints-deg", opts->joints_deg,
                  "The arm's current joints (deg; 4 values, or 5 with the wrist yaw): the trajectory starts with the "
                  "move from here to p0 (default: assumed at the config's start_joints_deg, said in the report)")
      ->expected(4, 5);
  sub->add_option("--capture-joints-deg", opts->capture_joints_deg,
                  "Arm joints at capture time (deg; 4 values; overrides start_joints_deg): p0 and the arm left out of the map")
      ->expected(4);
  addAllowRejectedCalib(sub, opts->allow_rejected_calib);
  sub->add_option("--seed", opts->seed, "Planner seed (overrides the config)")->check(nonNegativeNumber());
  sub->add_option("--grasp", opts->grasp_mode,
                  "How the grasp is chosen (overrides grasp.mode): candidates (top and side grasps from the "
                  "object's shape the hand and arm can make, planned in rank order) or centre (the paper's: the "
                  "hand point at the object's centre)");
  sub->add_option("--out", opts->out, "Output folder")->required();
  sub->add_flag("--json", opts->json, "Print the report as JSON on stdout");
  sub->add_flag("--rehearse", opts->rehearse,
                "Then rehearse the written run in physics (MuJoCo), as naograsp rehearse OUT: its verdicts on stdout, "
                "OUT/rehearsal.png and report.json's \"rehearsal\" entry");
  describeCommand(sub,
                  {{"naograsp grasp clouds/grasp_obstacle.pcd --calib calib/calib.yaml --config grasp/grasp.yaml "
                    "--out grasp_out",
                    "the whole grasp run on the bundled obstacle scene; trajectory.json for NAOqi in grasp_out/"}},
                  {kExitOk, kExitFailure, kExitBadInput, kExitNoPath, kExitRefused, kExitInterrupted});
  setCommand(sub, "grasp", [opts] { return runGraspCommand(*opts); });
}

}  // namespace naograsp::app
