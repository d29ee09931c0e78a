#include "host/detect/image_to_tensor.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace haptic::detect {

PixelRoi pixel_roi(const NormRect& r, int width, int height) {
  return {r.cx * width, r.cy * height, r.w * width, r.h * height, r.rot};
}

PixelRoi whole_image_roi(int width, int height) {
  return {0.5f * width, 0.5f * height, float(width), float(height), 0.f};
}

Letterbox pad_roi_to_square(PixelRoi& roi) {
  // PadRoi with tensor_aspect_ratio = 1.
  const float roi_aspect = roi.h / roi.w;
  Letterbox pad;
  if (1.f > roi_aspect) {
    pad.t = pad.b = (1.f - roi_aspect) / 2.f;
    roi.h = roi.w;
  } else {
    pad.l = pad.r = (1.f - 1.f / roi_aspect) / 2.f;
    roi.w = roi.h;
  }
  return pad;
}

Letterbox image_to_tensor(const cv::Mat& rgb, PixelRoi roi, int size, Border border, float* out) {
  if (rgb.type() != CV_8UC3 || rgb.empty())
    throw std::invalid_argument("image_to_tensor: expected a non-empty 8-bit 3-channel RGB frame");
  const bool finite = std::isfinite(roi.w) && std::isfinite(roi.h) && std::isfinite(roi.cx) &&
                      std::isfinite(roi.cy) && std::isfinite(roi.rot);
  if (!(roi.w > 0) || !(roi.h > 0) || !finite)
    throw std::invalid_argument("image_to_tensor: ROI of size " + std::to_string(roi.w) + "x" +
                                std::to_string(roi.h) + " is not a positive finite rectangle");
  const Letterbox pad = pad_roi_to_square(roi);
  const cv::RotatedRect rotated(cv::Point2f(roi.cx, roi.cy), cv::Size2f(roi.w, roi.h),
                                roi.rot * 180.f / static_cast<float>(std::numbers::pi));
  cv::Mat src_points;
  cv::boxPoints(rotated, src_points);  // bottom-left, top-left, top-right, bottom-right
  const float s = static_cast<float>(size);
  const float dst_corners[8] = {0.f, s, 0.f, 0.f, s, 0.f, s, s};
  const cv::Mat dst_points(4, 2, CV_32F, const_cast<float*>(dst_corners));
  const cv::Mat m = cv::getPerspectiveTransform(src_points, dst_points);
  cv::Mat warped;
  cv::warpPerspective(rgb, warped, m, cv::Size(size, size), cv::INTER_LINEAR,
                      border == Border::Zero ? cv::BORDER_CONSTANT : cv::BORDER_REPLICATE,
                      cv::Scalar::all(0));
  // MediaPipe warps the 8-bit image and converts afterwards (the rounding to 8 bits happens).
  cv::Mat dst(size, size, CV_32FC3, out);
  // GetValueRangeTransformation(0, 255, 0, 1) computes the scale in float.
  warped.convertTo(dst, CV_32FC3, double(1.f / 255.f), 0.0);
  return pad;
}

}  // namespace haptic::detect
