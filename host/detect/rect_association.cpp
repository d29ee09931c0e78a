#include "host/detect/rect_association.h"

#include <algorithm>

namespace haptic::detect {

std::vector<TrackedRect> associate_rects(const std::vector<NormRect>& palm_rects,
                                         const std::vector<TrackedRect>& tracked, float threshold,
                                         const std::vector<float>& palm_scores) {
  std::vector<TrackedRect> out;
  auto add = [&](TrackedRect e) {
    const AaBox box = unrotated_box(e.rect);
    float replaced_palm = -1;  // best score of the palm ROIs this tracked ROI replaces
    std::erase_if(out, [&](const TrackedRect& q) {
      if (box_iou(box, unrotated_box(q.rect)) <= threshold) return false;
      if (q.track_id < 0) replaced_palm = std::max(replaced_palm, q.palm_score);
      return true;
    });
    if (e.track_id >= 0 && replaced_palm >= 0) e.palm_score = replaced_palm;
    out.push_back(e);
  };
  for (size_t i = 0; i < palm_rects.size(); ++i)
    add({palm_rects[i], -1, i < palm_scores.size() ? palm_scores[i] : 0.f});
  for (const TrackedRect& t : tracked) add(t);
  return out;
}

}  // namespace haptic::detect
