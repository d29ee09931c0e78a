#pragma once
// From the landmark model's raw outputs to image landmarks and the next frame's ROI, as
// modules/hand_landmark/hand_landmark_cpu.pbtxt and hand_landmark_landmarks_to_roi.pbtxt do it:
//   project_landmarks  TensorsToLandmarksCalculator (x/224, y/224, z/224/0.4),
//                      LandmarkLetterboxRemovalCalculator, LandmarkProjectionCalculator
//                      (NORM_RECT), WorldLandmarkProjectionCalculator
//   landmarks_to_rect  the 12-landmark subset, HandLandmarksToRectCalculator and
//                      RectTransformationCalculator (scale 2.0, shift_y -0.1, square_long)
#include "host/detect/hand_models.h"
#include "host/detect/image_to_tensor.h"
#include "host/detect/norm_rect.h"

#include <array>

namespace haptic::detect {

constexpr int kLandmarks = 21, kLandmarkInput = 224;

// OpenPose order (DETECTOR.md §6): 0 wrist, 1-4 thumb, 5-8 index, 9-12 middle, 13-16 ring,
// 17-20 pinky.
struct HandLandmarks {
  std::array<float, 3 * kLandmarks> norm{};   // x, y normalised by the image's width and height;
                                              // z relative to the wrist, in the scale of x
  std::array<float, 3 * kLandmarks> world{};  // metres, rotated into the image's orientation
  float presence = 0, handedness = 0;
};

// ThresholdingCalculator threshold 0.5 with its strict comparison (Hands'
// min_tracking_confidence): a hand at or below it is dropped.
inline bool hand_present(float presence, float threshold = 0.5f) { return presence > threshold; }

// MediaPipe labels handedness for a mirrored (selfie) image: its "Left" (handedness output > 0.5)
// is the anatomical right hand in ordinary video (DETECTOR.md §6).
inline bool handedness_is_right(float handedness) { return handedness > 0.5f; }

// Landmarks of a crop taken at `roi` with letterbox `pad`, in the image.
HandLandmarks project_landmarks(const LandmarkRaw& raw, const NormRect& roi, const Letterbox& pad);

// The next frame's ROI of a hand whose image landmarks are `norm` on a width x height image.
NormRect landmarks_to_rect(const std::array<float, 3 * kLandmarks>& norm, int width, int height);

}  // namespace haptic::detect
