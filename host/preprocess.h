#pragma once
// Frames to network images (SPEC §3.4-3.5): the hand crop and the full frame, each an affine
// warp to 256x256 of the uint8 RGB frame, normalised per channel to float32 CHW. The network
// takes columns 32..223 itself, so these are the whole 256x256 images.
#include <opencv2/core.hpp>

#include <vector>

namespace haptic {

constexpr int kCropSize = 256;

// The uint8 RGB 256x256 patch centred on (cx, cy) with side `side` pixels. A left hand's frame
// is mirrored first and cx becomes W - cx - 1 (all in float32, as the official code does).
cv::Mat crop_patch(const cv::Mat& rgb, float cx, float cy, float side, bool left);

// The full-frame patch: centre (W/2, H/2), side max(W, H), same mirroring for a left hand.
cv::Mat full_frame_patch(const cv::Mat& rgb, bool left);

// (u8 - float32(255 mean)) / float32(255 std), ImageNet mean/std, RGB, CHW: writes 3*256*256
// floats to `out`.
void normalise_patch(const cv::Mat& patch, float* out);

// Convenience: the normalised tensors of the above.
void crop_tensor(const cv::Mat& rgb, float cx, float cy, float side, bool left, float* out);
void full_frame_tensor(const cv::Mat& rgb, bool left, float* out);

}  // namespace haptic
