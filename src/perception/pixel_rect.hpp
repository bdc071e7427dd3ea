#pragma once
// Internal to src/perception: the pixel rectangle around a set of points of an organized cloud.

#include <algorithm>
#include <vector>

#include "naograsp/perception/cloud.hpp"

namespace naograsp::perception::detail {

/// Columns [x0, x1) and rows [y0, y1).
struct PixelRect {
  int x0, y0, x1, y1;
};

/// Column and row of pixel indices of an image `width` wide, for indices that mostly come in ascending
/// order (the stages' index lists): the row is advanced, with a division only when an index leaves it.
class RowCursor {
 public:
  explicit RowCursor(int width) : w_(width) {}
  void at(int i, int& x, int& y) {
    if (i < start_ || i >= start_ + w_) row_ = i / w_, start_ = row_ * w_;
    x = i - start_, y = row_;
  }

 private:
  int w_, row_ = 0, start_ = 0;
};

/// The bounding rectangle of the pixels `idx` of organized cloud `c`, grown by `margin` and clipped.
inline PixelRect boundingRect(const Cloud& c, const std::vector<int>& idx, int margin) {
  const int W = int(c.width), H = int(c.height);
  PixelRect r{W, H, 0, 0};
  RowCursor rc(W);
  for (int i : idx) {
    int x, y;
    rc.at(i, x, y);
    r.x0 = std::min(r.x0, x), r.y0 = std::min(r.y0, y), r.x1 = std::max(r.x1, x + 1), r.y1 = std::max(r.y1, y + 1);
  }
  r.x0 = std::max(0, r.x0 - margin), r.y0 = std::max(0, r.y0 - margin);
  r.x1 = std::min(W, r.x1 + margin), r.y1 = std::min(H, r.y1 + margin);
  return r;
}

}  // namespace naograsp::perception::detail
