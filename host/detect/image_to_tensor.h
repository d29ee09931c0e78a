#pragma once
// ImageToTensorCalculator on the CPU (calculators/tensor/image_to_tensor_calculator.cc,
// image_to_tensor_utils.cc, image_to_tensor_converter_opencv.cc): a rotated region of an RGB
// frame warped to a square float tensor in [0, 1], with the region first padded to the tensor's
// aspect ratio (keep_aspect_ratio) and that letterbox padding returned, since the detections and
// landmarks found in the tensor must be mapped back through it.
#include "host/detect/norm_rect.h"

#include <opencv2/core.hpp>

namespace haptic::detect {

// Letterbox padding as fractions of the tensor: left, top, right, bottom.
struct Letterbox {
  float l = 0, t = 0, r = 0, b = 0;
};

enum class Border {
  Zero,       // palm detection: border_mode BORDER_ZERO
  Replicate,  // landmarks: border_mode unset, which MediaPipe maps to BORDER_REPLICATE
};

// A rotated rectangle in pixels (centre, size, rotation in radians as in NormRect).
struct PixelRoi {
  float cx = 0, cy = 0, w = 0, h = 0, rot = 0;
};

// The ROI of a NormRect on a width x height image (GetRoi), and of the whole image (no rect).
PixelRoi pixel_roi(const NormRect& r, int width, int height);
PixelRoi whole_image_roi(int width, int height);

// PadRoi for a square tensor: widens the shorter side of `roi` to the longer one and returns
// the padding fractions.
Letterbox pad_roi_to_square(PixelRoi& roi);

// Warps `roi` of `rgb` (CV_8UC3, RGB) into out[size*size*3] (NHWC, RGB, v/255): pads the ROI to a
// square, maps its cv::boxPoints corners to (0,S),(0,0),(S,0),(S,S) with warpPerspective
// INTER_LINEAR on the 8-bit image, then converts. Returns the letterbox padding.
// A frame that is not 8-bit 3-channel, or an ROI with a non-positive or non-finite size, is a
// std::invalid_argument (the tracker's own bug, not the user's input).
Letterbox image_to_tensor(const cv::Mat& rgb, PixelRoi roi, int size, Border border, float* out);

}  // namespace haptic::detect
