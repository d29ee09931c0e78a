#pragma once
// AssociationNormRectCalculator (calculators/util/association_calculator.h,
// association_norm_rect_calculator.cc) as hand_landmark_tracking_cpu.pbtxt uses it: the ROIs from
// this frame's palm detections, then the ROIs tracked from the previous frame's landmarks, each
// added in turn to a list from which it first removes every element it overlaps with axis-aligned
// IoU > threshold (rotation ignored). So a tracked ROI replaces a palm ROI of the same hand.
#include "host/detect/norm_rect.h"

#include <vector>

namespace haptic::detect {

struct TrackedRect {
  NormRect rect;
  int track_id = -1;  // -1: new, from a palm detection
};

// The surviving rectangles in the calculator's output order.
std::vector<TrackedRect> associate_rects(const std::vector<NormRect>& palm_rects,
                                         const std::vector<TrackedRect>& tracked, float threshold = 0.5f);

}  // namespace haptic::detect
