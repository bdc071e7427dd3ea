#include "naograsp/workflow/frames.hpp"

namespace naograsp::workflow {

mapping::Box boxToTorso(const perception::OrientedBox& b, const calibration::Similarity& T) {
  mapping::Box box;
  box.T_torso_box.linear() = T.rotationMatrix() * b.axes;
  box.T_torso_box.translation() = T.apply(b.center);
  box.half_extents = 0.5 * T.scale * b.size_m;
  return box;
}

}  // namespace naograsp::workflow
