#pragma once
// AssociationNormRectCalculator (calculators/util/association_calculator.h,
// association_norm_rect_calculator.cc) as hand_landmark_tracking_cpu.pbtxt uses it: the ROIs from
// this frame's palm detections, then the ROIs tracked from the previous frame's landmarks, each
// added in turn to a list from which it first removes every element it overlaps with axis-aligned
// IoU > threshold (rotation ignored). So a tracked ROI replaces a palm ROI of the same hand.
// Not MediaPipe's: each rectangle carries a palm score (the side vote weighs frames by it,
// hand_sides.h). A palm ROI has its detection's; a tracked ROI has the one its track last had,
// refreshed to the best score among the palm ROIs it replaces (this frame's detector saw the
// hand there). The rectangles kept and their order are MediaPipe's either way.
#include "host/detect/norm_rect.h"

#include <vector>

namespace haptic::detect {

struct TrackedRect {
  NormRect rect;
  int track_id = -1;  // -1: new, from a palm detection
  float palm_score = 0;  // see above
};

// The surviving rectangles in the calculator's output order.
// `palm_scores`: one per palm rect (empty: 0 each).
std::vector<TrackedRect> associate_rects(const std::vector<NormRect>& palm_rects,
                                         const std::vector<TrackedRect>& tracked, float threshold = 0.5f,
                                         const std::vector<float>& palm_scores = {});

}  // namespace haptic::detect
