#include "host/preprocess.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <stdexcept>

namespace haptic {

cv::Mat crop_patch(const cv::Mat& rgb, float cx, float cy, float side, bool left) {
  if (rgb.type() != CV_8UC3 || rgb.empty())
    throw std::invalid_argument("crop_patch: expected a non-empty 8-bit 3-channel frame");
  // A fresh Mat for the mirror: flipping into a header that shares rgb's pixels would mirror
  // the caller's frame in place.
  cv::Mat frame;
  if (!left) {
    frame = rgb;
  } else {
    cv::flip(rgb, frame, 1);
    cx = float(rgb.cols) - cx - 1.0f;
  }
  // The three points are float32 on purpose: the official pipeline rounds them so, and the
  // patches differ in hundreds of values when they are computed in float64 (SPEC §3.4).
  const float half = side / 2.0f;
  const cv::Point2f src[3] = {{cx, cy}, {cx, cy + half}, {cx + half, cy}};
  const float c = kCropSize / 2.0f, e = float(kCropSize);
  const cv::Point2f dst[3] = {{c, c}, {c, e}, {e, c}};
  cv::Mat m = cv::getAffineTransform(src, dst);
  cv::Mat patch;
  cv::warpAffine(frame, patch, m, cv::Size(kCropSize, kCropSize), cv::INTER_LINEAR,
                 cv::BORDER_CONSTANT, cv::Scalar(0, 0, 0));
  return patch;
}

cv::Mat full_frame_patch(const cv::Mat& rgb, bool left) {
  return crop_patch(rgb, float(rgb.cols) / 2.0f, float(rgb.rows) / 2.0f,
                    float(std::max(rgb.cols, rgb.rows)), left);
}

void normalise_patch(const cv::Mat& patch, float* out) {
  if (patch.type() != CV_8UC3 || patch.rows != kCropSize || patch.cols != kCropSize)
    throw std::invalid_argument("normalise_patch: expected a 256x256 8-bit RGB patch");
  static const double mean[3] = {0.485, 0.456, 0.406}, stdev[3] = {0.229, 0.224, 0.225};
  float m[3], s[3];
  for (int k = 0; k < 3; ++k) m[k] = float(255.0 * mean[k]), s[k] = float(255.0 * stdev[k]);
  const size_t plane = size_t(kCropSize) * kCropSize;
  for (int y = 0; y < kCropSize; ++y) {
    const uint8_t* row = patch.ptr<uint8_t>(y);
    for (int x = 0; x < kCropSize; ++x)
      for (int k = 0; k < 3; ++k)
        out[k * plane + size_t(y) * kCropSize + x] = (float(row[3 * x + k]) - m[k]) / s[k];
  }
}

void crop_tensor(const cv::Mat& rgb, float cx, float cy, float side, bool left, float* out) {
  normalise_patch(crop_patch(rgb, cx, cy, side, left), out);
}

void full_frame_tensor(const cv::Mat& rgb, bool left, float* out) {
  normalise_patch(full_frame_patch(rgb, left), out);
}

}  // namespace haptic
