// The evaluation picture: per evaluated target a tile (truth vs found over the grey image), an error
// histogram and the summary lines. OpenCV stays in this file.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "naograsp/perception/png.hpp"

#include <algorithm>
#include <cstdio>

#include "naograsp/core/error.hpp"
#include "naograsp/perception/eval.hpp"

namespace naograsp::perception {

namespace {

constexpr int kTileW = 240, kTileH = 180, kCols = 5;

void text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.42, cv::Scalar c = {255, 255, 255}) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
}

cv::Mat tileFor(const FrameEval& f, const ObjectScore& s) {
  cv::Mat tile(kTileH, kTileW, CV_8UC3, cv::Scalar(40, 40, 40));
  const int W = int(f.width), H = int(f.height);
  if (H > 1 && f.rgba.size() == std::size_t(W) * std::size_t(H)) {
    cv::Mat bgra(H, W, CV_8UC4, const_cast<std::uint32_t*>(f.rgba.data())), grey, img;
    cv::cvtColor(bgra, grey, cv::COLOR_BGRA2GRAY);
    cv::cvtColor(grey, img, cv::COLOR_GRAY2BGR);
    img *= 0.6;
    std::vector<std::uint8_t> found(std::size_t(W) * std::size_t(H), 0);
    for (int i : s.found_indices) found[std::size_t(i)] = 1;
    int x0 = W, y0 = H, x1 = 0, y1 = 0;
    for (int i = 0; i < W * H; ++i) {
      const bool t = !f.object_of_point.empty() && f.object_of_point[std::size_t(i)] == s.object;
      const bool g = found[std::size_t(i)] != 0;
      if (!t && !g) continue;
      const int x = i % W, y = i / W;
      x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
      img.at<cv::Vec3b>(y, x) = t && g ? cv::Vec3b(0, 200, 0) : t ? cv::Vec3b(230, 120, 0) : cv::Vec3b(0, 0, 255);
    }
    if (x1 < x0) x0 = 0, y0 = 0, x1 = W - 1, y1 = H - 1;
    // Crop around truth and found with a margin, at the tile's aspect ratio.
    const int cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
    int hw = std::max({(x1 - x0) / 2 + 25, (y1 - y0) / 2 * kTileW / kTileH + 25, 60});
    int hh = hw * kTileH / kTileW;
    hw = std::min(hw, W / 2), hh = std::min(hh, H / 2);
    const int rx = std::clamp(cx - hw, 0, W - 2 * hw), ry = std::clamp(cy - hh, 0, H - 2 * hh);
    cv::Mat crop = img(cv::Rect(rx, ry, 2 * hw, 2 * hh)), scaled;
    cv::resize(crop, scaled, cv::Size(kTileW, kTileH), 0, 0, cv::INTER_NEAREST);
    scaled.copyTo(tile);
  }
  char line[128];
  std::snprintf(line, sizeof line, "%s obj %d  %s", s.file.c_str(), s.object, s.category.c_str());
  text(tile, line, {4, 14});
  if (s.found) {
    std::snprintf(line, sizeof line, "err %.1f mm  IoU %.2f", s.centroid_error_mm, s.iou);
    const cv::Scalar c = s.centroid_error_mm <= 10 ? cv::Scalar(120, 255, 120)
                         : s.centroid_error_mm <= 20 ? cv::Scalar(0, 220, 255) : cv::Scalar(80, 80, 255);
    text(tile, line, {4, kTileH - 8}, 0.48, c);
  } else {
    text(tile, "NOT FOUND", {4, kTileH - 8}, 0.5, cv::Scalar(80, 80, 255));
  }
  cv::rectangle(tile, cv::Rect(0, 0, kTileW, kTileH), cv::Scalar(90, 90, 90), 1);
  return tile;
}

cv::Mat histogram(const std::vector<FrameEval>& frames, int width) {
  const int h = 200, bins = 13;  // 0-2, 2-4, ..., 22-24, >= 24 mm
  cv::Mat img(h, width, CV_8UC3, cv::Scalar(30, 30, 30));
  std::vector<int> count(bins, 0);
  for (const auto& f : frames)
    for (const auto& s : f.scores) {
      const double e = s.found ? s.centroid_error_mm : 1e9;
      count[std::size_t(std::min(bins - 1, int(e / 2.0)))]++;
    }
  const int peak = std::max(1, *std::max_element(count.begin(), count.end()));
  const int left = 50, bw = (width - left - 20) / bins, base = h - 30;
  for (int b = 0; b < bins; ++b) {
    const int bh = count[std::size_t(b)] * (base - 40) / peak;
    const cv::Scalar c = b < 5 ? cv::Scalar(120, 220, 120) : b < 10 ? cv::Scalar(0, 200, 255) : cv::Scalar(80, 80, 255);
    cv::rectangle(img, cv::Rect(left + b * bw + 2, base - bh, bw - 4, bh), c, cv::FILLED);
    if (count[std::size_t(b)]) text(img, std::to_string(count[std::size_t(b)]), {left + b * bw + bw / 2 - 5, base - bh - 4});
    text(img, b == bins - 1 ? ">=24" : std::to_string(2 * b), {left + b * bw, base + 16}, 0.4);
  }
  text(img, "visible-centroid error histogram (mm, 2 mm bins; not found counted in the last bin)", {left, 20}, 0.5);
  return img;
}

}  // namespace

std::string renderEvalPng(const std::vector<FrameEval>& frames) {
  std::vector<std::pair<const FrameEval*, const ObjectScore*>> items;
  for (const auto& f : frames)
    for (const auto& s : f.scores) items.push_back({&f, &s});
  const int rows = std::max(1, int((items.size() + kCols - 1) / kCols));
  const int width = kCols * kTileW, head = 70;
  cv::Mat canvas(head + rows * kTileH + 200, width, CV_8UC3, cv::Scalar(20, 20, 20));
  const EvalSummary s = summarize(frames);
  char line[256];
  std::snprintf(line, sizeof line, "%zu frames, %zu objects, %zu colour-unique targets: within 10 mm %zu, within 20 mm %zu, "
                "median error %.1f mm, median IoU %.2f", s.frames, s.objects, s.targets, s.within_10mm, s.within_20mm,
                s.median_error_mm, s.median_iou);
  text(canvas, line, {8, 22}, 0.5);
  text(canvas, "blue: labelled only   red: found only   green: both", {8, 48}, 0.5, cv::Scalar(200, 200, 200));
  for (std::size_t k = 0; k < items.size(); ++k) {
    const cv::Mat t = tileFor(*items[k].first, *items[k].second);
    t.copyTo(canvas(cv::Rect(int(k % kCols) * kTileW, head + int(k / kCols) * kTileH, kTileW, kTileH)));
  }
  histogram(frames, width).copyTo(canvas(cv::Rect(0, head + rows * kTileH, width, 200)));
  return encodePng(canvas.cols, canvas.rows, canvas.channels(), canvas.ptr<std::uint8_t>(0), canvas.step[0]);
}

}  // namespace naograsp::perception
