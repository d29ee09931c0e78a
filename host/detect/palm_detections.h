#pragma once
// From the palm model's raw outputs to hand ROIs, as modules/palm_detection/palm_detection_cpu.pbtxt
// and modules/hand_landmark/palm_detection_detection_to_roi.pbtxt do it:
//   decode_palms      TensorsToDetectionsCalculator (XYWH boxes, 7 keypoints, sigmoid score)
//   weighted_nms      NonMaxSuppressionCalculator (IoU 0.3, WEIGHTED)
//   remove_letterbox  DetectionLetterboxRemovalCalculator
//   palm_to_rect      DetectionsToRectsCalculator (rotation from keypoints 0 -> 2) and
//                     RectTransformationCalculator (scale 2.6, shift_y -0.5, square_long)
#include "host/detect/hand_models.h"
#include "host/detect/image_to_tensor.h"
#include "host/detect/norm_rect.h"

#include <array>
#include <vector>

namespace haptic::detect {

constexpr int kPalmAnchors = 2016, kPalmCoords = 18, kPalmKeypoints = 7;
constexpr int kPalmInput = 192;

// MediaPipe's Detection as the palm graph fills it, in the tensor's (or after letterbox removal,
// the image's) normalised coordinates. The box is kept as (xmin, ymin, width, height) like
// LocationData's relative_bounding_box, so the arithmetic rounds as MediaPipe's does.
struct PalmDetection {
  float xmin = 0, ymin = 0, width = 0, height = 0;
  std::array<float, 2 * kPalmKeypoints> keypoints{};  // (x, y) per keypoint; 0 wrist centre,
                                                      // 2 middle-finger MCP
  float score = 0;
  AaBox box() const { return {xmin, ymin, xmin + width, ymin + height}; }
};

struct PalmOptions {
  float min_score = 0.5f;       // min_score_thresh (Hands' min_detection_confidence)
  float score_clip = 100.f;     // score_clipping_thresh
  float nms_iou = 0.3f;         // min_suppression_threshold
};

// Decodes every anchor whose score (sigmoid of the logit clipped to +-score_clip) is >= min_score
// and whose box has a non-negative, non-NaN width and height, in anchor order. `raw` must hold
// 2016*18 regressors and 2016 logits (std::invalid_argument otherwise: the backend's bug).
std::vector<PalmDetection> decode_palms(const PalmRaw& raw, const PalmOptions& opt = {});

// Weighted non-maximum suppression: repeatedly takes the best remaining detection, gathers every
// remaining detection with IoU > iou to it (itself included) and outputs their score-weighted
// mean box and keypoints with the best one's score. Ties in score keep the input order.
std::vector<PalmDetection> weighted_nms(const std::vector<PalmDetection>& dets, float iou);

// Maps detections from the letterboxed tensor back to the image.
void remove_letterbox(std::vector<PalmDetection>& dets, const Letterbox& pad);

// The landmark ROI of a palm detection on a width x height image.
NormRect palm_to_rect(const PalmDetection& d, int width, int height);

// Everything above for one frame: decode, NMS, letterbox removal (in NMS order, best first).
std::vector<PalmDetection> palm_detections(const PalmRaw& raw, const Letterbox& pad,
                                           const PalmOptions& opt = {});

}  // namespace haptic::detect
