// rehearsal.png: one panel per commanded joint (commanded black, simulated red, deg; the hand 0..1) and one of
// the object's height (mm), over the simulated time, with p0 .. p4 marked.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "naograsp/perception/png.hpp"
#include "naograsp/physics/rehearsal.hpp"

namespace naograsp::physics {

namespace {

constexpr int kWidth = 960, kPanelH = 118, kLeft = 120, kRight = 20, kTop = 30, kGap = 16;
const cv::Scalar kBlack(0, 0, 0), kSim(40, 40, 220), kGrid(215, 215, 215), kMark(170, 110, 30);

void text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.42, cv::Scalar c = kBlack) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
}

std::string fmt(const char* f, double v) {
  char b[48];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace

std::string rehearsalPng(const RehearsalResult& r) {
  const int panels = int(r.joints.size()) + 1;
  const int height = kTop + panels * (kPanelH + kGap) + 30;
  cv::Mat img(height, kWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  const double t_end = r.samples.empty() ? 1.0 : std::max(1e-3, r.samples.back().t_s);
  const int plot_w = kWidth - kLeft - kRight;
  auto px = [&](double t) { return kLeft + int(std::lround(t / t_end * plot_w)); };
  text(img, "rehearsal (" + r.engine + "): commanded (black) vs simulated (red); dynamics " +
                (r.dynamics_pass ? "pass" : "fail") + ", grasp (indicative) " + (r.grasp_pass ? "pass" : "fail"),
       {10, 20}, 0.48);
  for (int p = 0; p < panels; ++p) {
    const int y0 = kTop + p * (kPanelH + kGap), y1 = y0 + kPanelH;
    const bool object = p == int(r.joints.size());
    const bool hand = !object && p == int(r.joints.size()) - 1;
    // Values and range.
    std::vector<double> cmd, sim;
    for (const auto& s : r.samples) {
      if (object) {
        sim.push_back(s.object_position.z() * 1000.0);
      } else {
        const double f = hand ? 1.0 : 180.0 / kPi;
        cmd.push_back(s.q_cmd[std::size_t(p)] * f);
        sim.push_back(s.q_sim[std::size_t(p)] * f);
      }
    }
    double lo = 1e300, hi = -1e300;
    for (double v : cmd) lo = std::min(lo, v), hi = std::max(hi, v);
    for (double v : sim) lo = std::min(lo, v), hi = std::max(hi, v);
    if (!(hi > lo)) lo -= 1.0, hi += 1.0;
    const double pad = 0.08 * (hi - lo);
    lo -= pad, hi += pad;
    auto py = [&](double v) { return y1 - int(std::lround((v - lo) / (hi - lo) * kPanelH)); };
    cv::rectangle(img, {kLeft, y0}, {kLeft + plot_w, y1}, kGrid, 1);
    for (std::size_t w = 0; w < r.waypoint_times_s.size(); ++w) {
      const int x = px(r.waypoint_times_s[w]);
      cv::line(img, {x, y0}, {x, y1}, kMark, 1);
      if (p == 0) text(img, "p" + std::to_string(w), {x - 6, y0 - 3}, 0.38, kMark);
    }
    const std::string name = object ? "object z (mm)" : hand ? r.joints[std::size_t(p)].name + " (0-1)"
                                                             : r.joints[std::size_t(p)].name + " (deg)";
    text(img, name, {6, y0 + 16}, 0.4);
    text(img, fmt("%.4g", hi), {6, y0 + 34}, 0.36);
    text(img, fmt("%.4g", lo), {6, y1 - 2}, 0.36);
    if (!object) {
      const auto& j = r.joints[std::size_t(p)];
      text(img, "max err " + fmt(hand ? "%.3f" : "%.2f deg", hand ? j.max_tracking_error_rad : j.max_tracking_error_rad * 180.0 / kPi),
           {6, y0 + 52}, 0.34);
      if (j.saturated_s > 0) text(img, "sat " + fmt("%.3f s", j.saturated_s), {6, y0 + 68}, 0.34);
    }
    auto polyline = [&](const std::vector<double>& v, cv::Scalar c) {
      std::vector<cv::Point> pts;
      for (std::size_t i = 0; i < v.size(); ++i) pts.emplace_back(px(r.samples[i].t_s), py(v[i]));
      if (pts.size() > 1) cv::polylines(img, pts, false, c, 1, cv::LINE_AA);
    };
    polyline(cmd, kBlack);
    polyline(sim, kSim);
  }
  // Time axis.
  const int yb = kTop + panels * (kPanelH + kGap) - kGap;
  for (double t = 0.0; t <= t_end + 1e-9; t += 0.5) {
    const int x = px(t);
    cv::line(img, {x, yb}, {x, yb + 5}, kBlack, 1);
    if (std::fmod(t + 1e-9, 1.0) < 1e-6) text(img, fmt("%.0f s", t), {x - 8, yb + 20}, 0.38);
  }
  return perception::encodePng(img.cols, img.rows, 3, img.data, img.step);
}

}  // namespace naograsp::physics
