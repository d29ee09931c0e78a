#pragma once
// A hand track's boxes on their way to crops (SPEC §3.1-3.3): gap filling, the official
// centre/scale representation and its smoothing, and the crop side per frame and per window.
// Everything after gap filling is float32, as in the official code, because the crops are
// sensitive to single rounding steps.
#include "host/boxes_file.h"

#include <optional>
#include <string>
#include <vector>

namespace haptic {

struct FilledTrack {
  std::vector<Box> boxes;   // one per frame, gaps filled
  std::vector<bool> valid;  // the frame had its own box
};

// Linear interpolation of centre and size between the nearest boxes before and after a gap;
// before the first / after the last box, the nearest box. Returns nullopt and sets `*why` when
// fewer than `min_fraction` of the frames (default half, --min-track-frames) have a box (the
// track is skipped with that warning).
constexpr double kMinTrackFrames = 0.5;
std::optional<FilledTrack> fill_gaps(const std::vector<std::optional<Box>>& boxes, std::string* why = nullptr,
                                     double min_fraction = kMinTrackFrames);

// Per frame centre c (pixels) and scale sigma = (w, h) * 1.5 / 100, row-major (T, 2) each.
struct CentreScale {
  std::vector<float> centre;
  std::vector<float> scale;
  size_t frames() const { return centre.size() / 2; }
};

CentreScale centre_scale(const std::vector<Box>& boxes);

enum class BoxSmoothing { Official, None };

// The official demo's smoothing: offsets minimising
//   0.02 |A(c+dc)| + 10 |A(s+ds)| + 0.05 (0.02 |dc| + 10 |ds|)
// (A = second differences in time, |.| the Frobenius norm) by 1000 steps of AdamW (lr 1e-3,
// betas 0.9/0.999, eps 1e-8, weight decay 0.01) in float32, reproducing PyTorch 1.13's CPU
// arithmetic step by step. Returns c + dc and s + ds.
CentreScale smooth_official(const CentreScale& in, int steps = 1000);

CentreScale smooth(const CentreScale& in, BoxSmoothing mode);

// side_t = 200 * max(sigma_x, sigma_y) * box_scale, float32, per frame.
std::vector<float> crop_sides(const CentreScale& cs, float box_scale);

// The float32 mean of the sides over a window's slots (frame index per slot, padded copies
// included), summed in slot order.
float window_box_size(const std::vector<float>& sides, const std::vector<int64_t>& slot_frames);

}  // namespace haptic
