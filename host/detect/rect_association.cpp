#include "host/detect/rect_association.h"

namespace haptic::detect {

std::vector<TrackedRect> associate_rects(const std::vector<NormRect>& palm_rects,
                                         const std::vector<TrackedRect>& tracked, float threshold) {
  std::vector<TrackedRect> out;
  auto add = [&](const TrackedRect& e) {
    const AaBox box = unrotated_box(e.rect);
    std::erase_if(out, [&](const TrackedRect& q) { return box_iou(box, unrotated_box(q.rect)) > threshold; });
    out.push_back(e);
  };
  for (const NormRect& r : palm_rects) add({r, -1});
  for (const TrackedRect& t : tracked) add(t);
  return out;
}

}  // namespace haptic::detect
