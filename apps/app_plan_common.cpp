#include "app_plan_common.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <optional>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "app_common.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/kinematics/forward.hpp"

namespace naograsp::app {

using planning::Obstacle;
using planning::PlanResult;
using planning::Scenario;

planning::PlannerSettings scenarioPlannerSettings(const Scenario& s, const PlanOptions& o) {
  planning::PlannerSettings st;
  st.step = s.step;
  st.use_grid = o.grid;
  st.lazy = o.lazy;
  st.record_trees = o.record_trees;
  if (o.fixed_radius) {
    st.radius_mode = planning::RadiusMode::kFixed;
    st.fixed_radius = s.neighbor_radius;
  }
  st.informed = o.informed;
  st.shortcut = o.shortcut;
  st.connect_first = o.connect_first;
  st.bridge = o.bridge;
  st.prune = o.prune;
  st.seed_trees = o.seed_trees;
  st.tighten = o.tighten;
  return st;
}

nlohmann::json resultJson(const PlanResult& r) {
  nlohmann::json j;
  j["status"] = toString(r.status);
  if (!r.message.empty()) j["message"] = r.message;
  j["solved"] = r.solved();
  j["cost"] = r.solved() ? nlohmann::json(r.cost) : nlohmann::json(nullptr);
  j["path_points"] = r.path.size();
  j["iterations"] = r.iterations;
  j["nodes"] = r.nodes;
  j["state_checks"] = r.state_checks;
  j["motion_checks"] = r.motion_checks;
  j["time_s"] = r.time_s;
  j["first_solution_time_s"] = r.solved() ? nlohmann::json(r.first_solution_time_s) : nlohmann::json(nullptr);
  j["first_solution_cost"] = r.solved() ? nlohmann::json(r.first_solution_cost) : nlohmann::json(nullptr);
  j["first_solution_iteration"] = r.first_solution_iteration;
  nlohmann::json h = nlohmann::json::array();
  for (const auto& c : r.cost_history) h.push_back({{"time_s", c.time_s}, {"iteration", c.iteration}, {"cost", c.cost}});
  j["cost_history"] = h;
  nlohmann::json p = nlohmann::json::array();
  for (const auto& q : r.path) p.push_back(toJson(Eigen::VectorXd(q)));
  j["path"] = p;
  return j;
}

namespace {
/// Shoulder, elbow, wrist and hand points (torso frame) of the right arm at q.
std::array<Vec3, 4> armLinkPoints(const kinematics::ArmModel& model, const JointVector& q) {
  kinematics::ArmData data(model);
  kinematics::forwardKinematics(model, q, data);
  using kinematics::ArmLink;
  return {data.T_torso_link[static_cast<int>(ArmLink::kShoulder)].translation(),
          data.T_torso_link[static_cast<int>(ArmLink::kElbow)].translation(),
          data.T_torso_link[static_cast<int>(ArmLink::kWrist)].translation(),
          data.T_torso_link[static_cast<int>(ArmLink::kHand)].translation()};
}
}  // namespace

std::string pathCsv(const Scenario& s, const PlanResult& r) {
  std::ostringstream ss;
  ss.precision(10);
  for (int i = 0; i < s.dim(); ++i) ss << (i ? "," : "") << "q" << i;
  std::optional<kinematics::ArmModel> arm;
  if (!s.robot.empty()) {
    arm = kinematics::ArmModel::nao(kinematics::Side::kRight, s.dim());
    ss << ",hand_x_m,hand_y_m,hand_z_m";
  }
  ss << "\n";
  for (const auto& q : r.path) {
    for (int i = 0; i < s.dim(); ++i) ss << (i ? "," : "") << q[i];
    if (arm) {
      const Vec3 h = armLinkPoints(*arm, q)[3];
      ss << "," << h.x() << "," << h.y() << "," << h.z();
    }
    ss << "\n";
  }
  return ss.str();
}

namespace {

/// A plotting panel: maps the rectangle [x0,x1]x[y0,y1] of two coordinates into a square image region.
struct Panel {
  cv::Mat img;
  double x0, x1, y0, y1;
  int ax, ay;  // coordinate indices shown
  static constexpr int m = 46;  // margin for the tick labels and axis names
  cv::Point px(double x, double y) const {
    const int w = img.cols, h = img.rows;
    return {m + static_cast<int>((x - x0) / (x1 - x0) * (w - 2 * m)),
            h - m - static_cast<int>((y - y0) / (y1 - y0) * (h - 2 * m))};
  }
  double scale() const { return (img.cols - 2 * m) / (x1 - x0); }
};

/// A panel with its frame, title, the bounds written at both ends of each axis and the axes' names.
Panel makePanel(int size, double x0, double x1, double y0, double y1, int ax, int ay, const std::string& title,
                const std::string& x_name, const std::string& y_name) {
  Panel p{cv::Mat(size, size, CV_8UC3, cv::Scalar(255, 255, 255)), x0, x1, y0, y1, ax, ay};
  const cv::Scalar black(0, 0, 0);
  constexpr int font = cv::FONT_HERSHEY_SIMPLEX;
  cv::rectangle(p.img, p.px(x0, y1), p.px(x1, y0), black, 1);
  cv::putText(p.img, title, {8, 20}, font, 0.5, black, 1, cv::LINE_AA);
  char b[32];
  int base = 0;
  for (double x : {x0, x1}) {
    std::snprintf(b, sizeof b, "%.3g", x);
    const int tw = cv::getTextSize(b, font, 0.4, 1, &base).width;
    const cv::Point a = p.px(x, y0);
    cv::line(p.img, a, a + cv::Point(0, 5), black, 1);
    cv::putText(p.img, b, {std::clamp(a.x - tw / 2, 0, size - tw), a.y + 18}, font, 0.4, black, 1, cv::LINE_AA);
  }
  for (double y : {y0, y1}) {
    std::snprintf(b, sizeof b, "%.3g", y);
    const int tw = cv::getTextSize(b, font, 0.4, 1, &base).width;
    const cv::Point a = p.px(x0, y);
    cv::line(p.img, a, a - cv::Point(5, 0), black, 1);
    cv::putText(p.img, b, {std::max(0, a.x - 8 - tw), a.y + 5}, font, 0.4, black, 1, cv::LINE_AA);
  }
  const int nw = cv::getTextSize(x_name, font, 0.42, 1, &base).width;
  cv::putText(p.img, x_name, {(size - nw) / 2, size - 12}, font, 0.42, black, 1, cv::LINE_AA);
  cv::putText(p.img, y_name, {Panel::m, Panel::m - 8}, font, 0.42, black, 1, cv::LINE_AA);
  return p;
}

void drawObstacle(Panel& p, const Obstacle& o) {
  const cv::Scalar fill(150, 150, 150);
  if (o.kind == Obstacle::Kind::kPolygon) {
    std::vector<cv::Point> pts;
    for (const auto& v : o.polygon) pts.push_back(p.px(v.x(), v.y()));
    cv::fillConvexPoly(p.img, pts, fill, cv::LINE_AA);
  } else if (o.kind == Obstacle::Kind::kSphere) {
    cv::circle(p.img, p.px(o.center[p.ax], o.center[p.ay]), static_cast<int>(o.radius * p.scale()), fill, -1,
               cv::LINE_AA);
  } else {
    cv::rectangle(p.img, p.px(o.min[p.ax], o.max[p.ay]), p.px(o.max[p.ax], o.min[p.ay]), fill, -1);
  }
}

void drawTreesAndPath(Panel& p, const PlanResult& r) {
  const cv::Scalar colours[2] = {cv::Scalar(200, 120, 40), cv::Scalar(60, 170, 60)};  // BGR: blue, green
  for (std::size_t t = 0; t < r.trees.size(); ++t) {
    const auto& tr = r.trees[t];
    for (std::size_t i = 0; i < tr.parent.size(); ++i) {
      const int par = tr.parent[i];
      if (par < 0) continue;
      const double* a = &tr.states[i * tr.dim];
      const double* b = &tr.states[static_cast<std::size_t>(par) * tr.dim];
      cv::line(p.img, p.px(a[p.ax], a[p.ay]), p.px(b[p.ax], b[p.ay]), colours[t % 2], 1, cv::LINE_AA);
    }
  }
  for (std::size_t i = 1; i < r.path.size(); ++i)
    cv::line(p.img, p.px(r.path[i - 1][p.ax], r.path[i - 1][p.ay]), p.px(r.path[i][p.ax], r.path[i][p.ay]),
             cv::Scalar(0, 0, 230), 3, cv::LINE_AA);
}


}  // namespace

void drawPlanPng(const std::string& path, const Scenario& s, const PlanResult& r) {
  const int size = 600;
  std::vector<cv::Mat> panels;
  const auto& lo = s.problem.low;
  const auto& hi = s.problem.high;
  auto endpoints = [&](Panel& p) {
    const cv::Point a = p.px(s.problem.start[p.ax], s.problem.start[p.ay]);
    const cv::Point g = p.px(s.problem.goal[p.ax], s.problem.goal[p.ay]);
    cv::circle(p.img, a, 6, cv::Scalar(0, 0, 0), -1, cv::LINE_AA);
    const int gr = std::max(6, static_cast<int>(s.problem.goal_radius * p.scale()));
    cv::circle(p.img, g, gr, cv::Scalar(0, 140, 255), 2, cv::LINE_AA);
    // Labels on the side away from the other end, so that they do not cover each other.
    const int side = g.x >= a.x ? 1 : -1;
    cv::putText(p.img, "start", a + cv::Point(side > 0 ? -48 : 9, -8), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
    cv::putText(p.img, "goal", g + cv::Point(side > 0 ? gr + 4 : -gr - 38, -8), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 100, 200), 1, cv::LINE_AA);
  };
  std::vector<std::pair<int, int>> axes;
  if (s.robot.empty()) {
    if (s.dim() == 2) axes = {{0, 1}};
    else axes = {{0, 1}, {0, 2}, {1, 2}};
  } else {
    axes = {{0, 1}, {2, 3}};
  }
  const char* names = "xyzabcd";
  std::vector<std::string> joint_names;
  if (!s.robot.empty()) joint_names = kinematics::ArmModel::nao(kinematics::Side::kRight, s.dim()).jointNames();
  auto axisName = [&](int i) {
    char b[96];
    if (s.robot.empty()) std::snprintf(b, sizeof b, "%c  [%.3g, %.3g]", names[i], lo[i], hi[i]);
    else std::snprintf(b, sizeof b, "q%d %s (rad), limits [%.3g, %.3g]", i, joint_names[static_cast<std::size_t>(i)].c_str(), lo[i], hi[i]);
    return std::string(b);
  };
  for (const auto& [ax, ay] : axes) {
    std::string title;
    if (s.robot.empty()) title = s.name + "  " + names[ax] + "-" + names[ay];
    else title = "joint space: " + joint_names[static_cast<std::size_t>(ax)] + " - " + joint_names[static_cast<std::size_t>(ay)];
    Panel p = makePanel(size, lo[ax], hi[ax], lo[ay], hi[ay], ax, ay, title, axisName(ax), axisName(ay));
    if (s.robot.empty())
      for (const auto& o : s.obstacles) drawObstacle(p, o);
    drawTreesAndPath(p, r);
    endpoints(p);
    panels.push_back(p.img);
  }
  if (!s.robot.empty()) {
    // The hand's path through the workspace among the torso and the boxes (torso frame, m).
    const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, s.dim());
    std::vector<std::array<Vec3, 4>> links;
    for (const auto& q : r.path) links.push_back(armLinkPoints(arm, q));
    for (const auto& [ax, ay] : std::vector<std::pair<int, int>>{{0, 2}, {0, 1}}) {
      Panel p = makePanel(size, -0.25, 0.35, ax == 0 && ay == 2 ? -0.25 : -0.45, ax == 0 && ay == 2 ? 0.35 : 0.15,
                          ax, ay, std::string("hand path, torso frame ") + names[ax] + "-" + names[ay] + " (m)",
                          std::string(1, names[ax]) + " (m)", std::string(1, names[ay]) + " (m)");
      Obstacle torso;
      torso.kind = Obstacle::Kind::kBox;
      torso.min = s.torso_min;
      torso.max = s.torso_max;
      drawObstacle(p, torso);
      for (const auto& o : s.obstacles) drawObstacle(p, o);
      for (std::size_t i = 0; i < links.size(); i += std::max<std::size_t>(1, links.size() / 12))
        for (int l = 0; l < 3; ++l)
          cv::line(p.img, p.px(links[i][l][ax], links[i][l][ay]), p.px(links[i][l + 1][ax], links[i][l + 1][ay]),
                   cv::Scalar(180, 180, 60), 1, cv::LINE_AA);
      for (std::size_t i = 1; i < links.size(); ++i)
        cv::line(p.img, p.px(links[i - 1][3][ax], links[i - 1][3][ay]), p.px(links[i][3][ax], links[i][3][ay]),
                 cv::Scalar(0, 0, 230), 2, cv::LINE_AA);
      panels.push_back(p.img);
    }
  }
  cv::Mat out;
  cv::hconcat(panels, out);
  char buf[200];
  if (r.solved())
    std::snprintf(buf, sizeof buf, "cost %.3f  points %zu  nodes %llu  iterations %llu  %.1f ms", r.cost,
                  r.path.size(), static_cast<unsigned long long>(r.nodes),
                  static_cast<unsigned long long>(r.iterations), r.time_s * 1e3);
  else
    std::snprintf(buf, sizeof buf, "no path (%s)", toString(r.status));
  cv::Mat legend(26, out.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(legend, buf, {8, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  int x = 8 + cv::getTextSize(buf, cv::FONT_HERSHEY_SIMPLEX, 0.5, 1, nullptr).width + 30;
  auto key = [&](const std::string& label, const cv::Scalar& col, int kind) {
    if (kind <= 1) cv::line(legend, {x, 13}, {x + 22, 13}, col, kind == 0 ? 3 : 1, cv::LINE_AA);
    else if (kind == 2) cv::rectangle(legend, {x, 6}, {x + 22, 20}, col, cv::FILLED);
    else if (kind == 3) cv::circle(legend, {x + 11, 13}, 6, col, -1, cv::LINE_AA);
    else cv::circle(legend, {x + 11, 13}, 6, col, 2, cv::LINE_AA);
    cv::putText(legend, label, {x + 28, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    x += 28 + cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, nullptr).width + 22;
  };
  key("path", cv::Scalar(0, 0, 230), 0);
  key("start tree", cv::Scalar(200, 120, 40), 1);
  key("goal tree", cv::Scalar(60, 170, 60), 1);
  key(s.robot.empty() ? "obstacles" : "torso and boxes", cv::Scalar(150, 150, 150), 2);
  key("start", cv::Scalar(0, 0, 0), 3);
  key("goal region", cv::Scalar(0, 140, 255), 4);
  if (!s.robot.empty()) key("arm along the path", cv::Scalar(180, 180, 60), 1);
  cv::vconcat(out, legend, out);
  writePng(path, out);
}

namespace {
/// Round tick values (1, 2 or 5 x 10^k apart) covering [lo, hi], about `want` of them.
std::vector<double> niceTicks(double lo, double hi, int want) {
  const double raw = (hi - lo) / std::max(1, want);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  std::vector<double> t;
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9 * step; v += step) t.push_back(std::abs(v) < 1e-12 * step ? 0.0 : v);
  return t;
}
}  // namespace

void drawCostPng(const std::string& path, const std::string& title, const std::vector<CostCurve>& curves,
                 double reference_cost, const std::string& reference_label) {
  constexpr int font = cv::FONT_HERSHEY_SIMPLEX;
  const cv::Scalar black(0, 0, 0);
  // The legend's width follows its longest entry.
  std::vector<std::string> entries;
  int legend_w = 0;
  for (const auto& c : curves) {
    char b[64] = "";
    if (c.success >= 0) std::snprintf(b, sizeof b, " (%.0f%% solved)", 100.0 * c.success);
    entries.push_back(c.label + b);
    int base = 0;
    legend_w = std::max(legend_w, cv::getTextSize(entries.back(), font, 0.45, 1, &base).width);
  }
  const int w = std::max(900, 620 + legend_w + 60), ml = 80, mr = legend_w + 70, mt = 34, mb = 56;
  const int h = std::max(560, mt + mb + 40 + 22 * static_cast<int>(curves.size()));
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  double t0 = 1e9, t1 = 0, c0 = 1e18, c1 = 0;
  for (const auto& c : curves)
    for (std::size_t i = 0; i < c.time_s.size(); ++i)
      if (std::isfinite(c.cost[i]) && c.time_s[i] > 0) {
        t0 = std::min(t0, c.time_s[i]);
        t1 = std::max(t1, c.time_s[i]);
        c0 = std::min(c0, c.cost[i]);
        c1 = std::max(c1, c.cost[i]);
      }
  if (std::isfinite(reference_cost)) c0 = std::min(c0, reference_cost);
  if (!(t1 > t0)) {
    t0 = 1e-4;
    t1 = 1.0;
  }
  if (!(c1 > c0)) c1 = c0 + 1.0;
  const double lt0 = std::log10(t0), lt1 = std::log10(t1), pad = 0.05 * (c1 - c0);
  c0 -= pad;
  c1 += pad;
  auto px = [&](double t, double c) {
    return cv::Point(ml + static_cast<int>((std::log10(t) - lt0) / (lt1 - lt0) * (w - ml - mr)),
                     h - mb - static_cast<int>((c - c0) / (c1 - c0) * (h - mt - mb)));
  };
  // Time: grid and labels at the decades (and 2, 5 x when fewer than three decades show).
  const bool fine = lt1 - lt0 < 3;
  for (int e = static_cast<int>(std::floor(lt0)); e <= static_cast<int>(std::ceil(lt1)); ++e)
    for (double m : {1.0, 2.0, 5.0}) {
      if (m != 1.0 && !fine) continue;
      const double t = m * std::pow(10.0, e);
      if (t < t0 || t > t1) continue;
      const cv::Point a = px(t, c0);
      cv::line(img, a, {a.x, mt}, m == 1.0 ? cv::Scalar(215, 215, 215) : cv::Scalar(235, 235, 235), 1);
      char b[32];
      if (t >= 1) std::snprintf(b, sizeof b, "%g s", t);
      else std::snprintf(b, sizeof b, "%g ms", t * 1e3);
      int base = 0;
      const int tw = cv::getTextSize(b, font, 0.42, 1, &base).width;
      cv::putText(img, b, {a.x - tw / 2, h - mb + 18}, font, 0.42, black, 1, cv::LINE_AA);
    }
  // Cost: round ticks.
  for (double c : niceTicks(c0, c1, 6)) {
    const cv::Point a = px(t0, c);
    cv::line(img, {ml, a.y}, {w - mr, a.y}, cv::Scalar(235, 235, 235), 1);
    cv::line(img, {ml - 5, a.y}, {ml, a.y}, black, 1);
    char b[32];
    std::snprintf(b, sizeof b, "%g", c);
    int base = 0;
    const int tw = cv::getTextSize(b, font, 0.42, 1, &base).width;
    cv::putText(img, b, {ml - 9 - tw, a.y + 5}, font, 0.42, black, 1, cv::LINE_AA);
  }
  cv::rectangle(img, {ml, mt}, {w - mr, h - mb}, black, 1);
  if (std::isfinite(reference_cost)) {
    const cv::Point a = px(t0, reference_cost), b = px(t1, reference_cost);
    for (int x = a.x; x < b.x; x += 10) cv::line(img, {x, a.y}, {std::min(x + 5, b.x), a.y}, cv::Scalar(90, 90, 90), 1);
    char lb[96];
    std::snprintf(lb, sizeof lb, "%s %.4g", reference_label.c_str(), reference_cost);
    cv::putText(img, lb, {a.x + 6, a.y - 5}, font, 0.42, cv::Scalar(70, 70, 70), 1, cv::LINE_AA);
  }
  const cv::Scalar pal[] = {{0, 0, 220}, {200, 100, 0}, {0, 160, 0}, {160, 0, 160}, {0, 140, 220},
                            {120, 120, 0}, {60, 60, 60}, {0, 80, 160}, {200, 0, 80}};
  for (std::size_t k = 0; k < curves.size(); ++k) {
    const auto& c = curves[k];
    const cv::Scalar col = pal[k % 9];
    for (std::size_t i = 1; i < c.time_s.size(); ++i) {
      if (!std::isfinite(c.cost[i - 1]) || !std::isfinite(c.cost[i]) || c.time_s[i - 1] <= 0) continue;
      cv::line(img, px(c.time_s[i - 1], c.cost[i - 1]), px(c.time_s[i], c.cost[i]), col, 2, cv::LINE_AA);
    }
    const int y = mt + 20 + 22 * static_cast<int>(k);
    cv::line(img, {w - mr + 12, y}, {w - mr + 37, y}, col, 2);
    cv::putText(img, entries[k], {w - mr + 44, y + 5}, font, 0.45, black, 1, cv::LINE_AA);
  }
  cv::putText(img, title, {ml, 22}, font, 0.5, black, 1, cv::LINE_AA);
  cv::putText(img, "time since the start of the run (log scale)", {ml + (w - ml - mr) / 2 - 150, h - 14}, font, 0.45, black,
              1, cv::LINE_AA);
  // The cost axis' name, written upwards along the left edge.
  {
    const std::string yl = "median best path cost (scenario units)";
    int base = 0;
    const cv::Size sz = cv::getTextSize(yl, font, 0.45, 1, &base);
    cv::Mat label(sz.height + base + 4, sz.width + 4, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(label, yl, {2, sz.height + 1}, font, 0.45, black, 1, cv::LINE_AA);
    cv::Mat up;
    cv::rotate(label, up, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int y = std::max(0, mt + (h - mt - mb - up.rows) / 2);
    if (y + up.rows <= h && up.cols + 4 <= ml) up.copyTo(img(cv::Rect(4, y, up.cols, up.rows)));
  }
  writePng(path, img);
}

}  // namespace naograsp::app
