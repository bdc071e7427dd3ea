// The colour stages, on OpenCV: BGR(A) -> HSV conversion, the H-S histogram, median filter and morphology.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cstring>

#include "naograsp/perception/color.hpp"
#include "perception/pixel_rect.hpp"

namespace naograsp::perception {

namespace {

using Roi = detail::PixelRect;
inline Roi boundingRoi(const Cloud& c, const std::vector<int>& idx, int margin) {
  return detail::boundingRect(c, idx, margin);
}

}  // namespace

void setImageThreads(int n) { cv::setNumThreads(n > 0 ? n : -1); }

std::vector<std::uint8_t> hsvOfPoints(const Cloud& c, const std::vector<int>& idx) {
  std::vector<std::uint8_t> out(idx.size() * 3);
  if (idx.empty() || !c.hasColor()) return out;
  // The points' colours gathered into one strip and converted at once, organized or not: the conversion is
  // per pixel, and the points' bounding rectangle in an image is often several times their number.
  cv::Mat strip(1, int(idx.size()), CV_8UC4);
  auto* px = strip.ptr<std::uint32_t>(0);
  for (std::size_t k = 0; k < idx.size(); ++k) px[k] = c.rgba[std::size_t(idx[k])];
  cv::Mat hsv;
  cv::cvtColor(strip, hsv, cv::COLOR_BGR2HSV);
  std::memcpy(out.data(), hsv.ptr<std::uint8_t>(0), out.size());
  return out;
}

Result<HsvRange> chooseHsvRange(const Cloud& cloud, const std::vector<int>& idx, const ColorParams& p,
                                const std::vector<std::uint8_t>* pre) {
  if (!cloud.hasColor()) return Result<HsvRange>::failure(Status::kInvalidInput, "the cloud has no colour");
  const std::vector<std::uint8_t> own = pre ? std::vector<std::uint8_t>() : hsvOfPoints(cloud, idx);
  const std::vector<std::uint8_t>& hsv = pre ? *pre : own;
  const int nh = (180 + p.hue_bin - 1) / p.hue_bin, ns = (256 + p.sat_bin - 1) / p.sat_bin;
  std::vector<double> hist(std::size_t(nh) * ns, 0.0);
  std::size_t voters = 0;
  for (std::size_t k = 0; k < idx.size(); ++k) {
    const std::uint8_t* v = &hsv[3 * k];
    if (v[1] < p.min_saturation || v[2] < p.min_value) continue;
    hist[std::size_t(v[0] / p.hue_bin) * ns + v[1] / p.sat_bin] += 1;
    ++voters;
  }
  if (voters == 0)
    return Result<HsvRange>::failure(Status::kNotFound, "no above-plane point is saturated enough (S >= " +
                                                            std::to_string(p.min_saturation) + ") to choose a colour");
  // Peak of the H-S histogram, hue smoothed over the neighbouring bins (circular: red straddles 0).
  int best_h = 0;
  double best = -1;
  for (int h = 0; h < nh; ++h)
    for (int s = 0; s < ns; ++s) {
      const double v = hist[std::size_t(h) * ns + s] + 0.5 * hist[std::size_t((h + 1) % nh) * ns + s] +
                       0.5 * hist[std::size_t((h + nh - 1) % nh) * ns + s];
      if (v > best) best = v, best_h = h;
    }
  // Circular mean hue of the saturated points in the peak's hue bins.
  // Hues are 8-bit, so count each hue value once and take the trigonometry per value, not per point.
  std::array<std::size_t, 256> per_hue{};
  for (std::size_t k = 0; k < idx.size(); ++k) {
    const std::uint8_t* v = &hsv[3 * k];
    if (v[1] < p.min_saturation || v[2] < p.min_value) continue;
    ++per_hue[v[0]];
  }
  double sx = 0, sy = 0;
  for (int hue = 0; hue < 256; ++hue) {
    if (per_hue[std::size_t(hue)] == 0) continue;
    const int hb = hue / p.hue_bin;
    const int dist = std::min((hb - best_h + nh) % nh, (best_h - hb + nh) % nh);
    if (dist > 1) continue;
    const double ang = double(hue) * 2.0 * kPi / 180.0;
    sx += double(per_hue[std::size_t(hue)]) * std::cos(ang), sy += double(per_hue[std::size_t(hue)]) * std::sin(ang);
  }
  double mean = std::atan2(sy, sx) * 180.0 / (2.0 * kPi);
  if (mean < 0) mean += 180.0;
  const int c = int(std::lround(mean)) % 180;
  HsvRange r;
  r.h_lo = (c - p.hue_halfwidth + 180) % 180;
  r.h_hi = (c + p.hue_halfwidth) % 180;
  if (2 * p.hue_halfwidth >= 179) r.h_lo = 0, r.h_hi = 179;
  r.s_lo = p.min_saturation;
  r.s_hi = 255;
  r.v_lo = p.min_value;
  r.v_hi = 255;
  return r;
}

std::vector<int> segmentColor(const Cloud& cloud, const std::vector<int>& idx, const HsvRange& range,
                              std::vector<std::uint8_t>* mask, const std::vector<std::uint8_t>* pre) {
  std::vector<int> out;
  if (!cloud.hasColor()) return out;
  const std::vector<std::uint8_t> own = pre ? std::vector<std::uint8_t>() : hsvOfPoints(cloud, idx);
  const std::vector<std::uint8_t>& hsv = pre ? *pre : own;
  if (mask) mask->assign(cloud.size(), 0);
  for (std::size_t k = 0; k < idx.size(); ++k) {
    if (!range.contains(hsv[3 * k], hsv[3 * k + 1], hsv[3 * k + 2])) continue;
    out.push_back(idx[k]);
    if (mask) (*mask)[std::size_t(idx[k])] = 255;
  }
  return out;
}

std::vector<int> filterMask(const Cloud& cloud, std::vector<std::uint8_t>& mask, const std::vector<int>& allowed,
                            const MaskParams& p) {
  std::vector<int> out;
  if (!cloud.organized() || mask.size() != cloud.size() || allowed.empty()) return out;
  const int margin = std::max({p.median_ksize, p.open_ksize, p.close_ksize});
  // Filter only around the mask's own pixels: nothing outside their bounding box (+ kernel) can change.
  std::vector<int> on;
  for (int i : allowed)
    if (mask[std::size_t(i)]) on.push_back(i);
  if (on.empty()) return out;
  const Roi r = boundingRoi(cloud, on, margin);
  cv::Mat full(int(cloud.height), int(cloud.width), CV_8UC1, mask.data());
  cv::Mat roi = full(cv::Rect(r.x0, r.y0, r.x1 - r.x0, r.y1 - r.y0));
  cv::Mat a = roi.clone(), b;
  if (p.median_ksize > 1) cv::medianBlur(a, b, p.median_ksize), std::swap(a, b);
  if (p.open_ksize > 1)
    cv::morphologyEx(a, b, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_ELLIPSE, {p.open_ksize, p.open_ksize})),
        std::swap(a, b);
  if (p.close_ksize > 1)
    cv::morphologyEx(a, b, cv::MORPH_CLOSE,
                     cv::getStructuringElement(cv::MORPH_ELLIPSE, {p.close_ksize, p.close_ksize})),
        std::swap(a, b);
  std::fill(mask.begin(), mask.end(), 0);
  const int W = int(cloud.width);
  detail::RowCursor rc(W);
  for (int i : allowed) {
    int x, y;
    rc.at(i, x, y);
    if (x < r.x0 || x >= r.x1 || y < r.y0 || y >= r.y1) continue;
    if (a.at<std::uint8_t>(y - r.y0, x - r.x0) == 0) continue;
    mask[std::size_t(i)] = 255;
    out.push_back(i);
  }
  return out;
}

}  // namespace naograsp::perception
