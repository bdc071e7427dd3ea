#include "naograsp/perception/cloud.hpp"

#include <limits>

namespace naograsp::perception {

void Cloud::resize(std::uint32_t w, std::uint32_t h, bool color, bool labels) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  width = w;
  height = h;
  xyz.assign(std::size_t(w) * h, Xyz{nan, nan, nan});
  rgba.assign(color ? xyz.size() : 0, packRgba(0, 0, 0));
  label.assign(labels ? xyz.size() : 0, 0u);
}

std::size_t Cloud::countFinite() const {
  std::size_t n = 0;
  for (const Xyz& p : xyz) n += p.finite() ? 1 : 0;
  return n;
}

Cloud extractIndices(const Cloud& in, const std::vector<int>& indices) {
  Cloud out;
  out.width = static_cast<std::uint32_t>(indices.size());
  out.height = 1;
  out.xyz.reserve(indices.size());
  for (int i : indices) out.xyz.push_back(in.xyz[i]);
  if (in.hasColor()) {
    out.rgba.reserve(indices.size());
    for (int i : indices) out.rgba.push_back(in.rgba[i]);
  }
  if (in.hasLabel()) {
    out.label.reserve(indices.size());
    for (int i : indices) out.label.push_back(in.label[i]);
  }
  for (int k = 0; k < 7; ++k) out.viewpoint[k] = in.viewpoint[k];
  return out;
}

}  // namespace naograsp::perception
