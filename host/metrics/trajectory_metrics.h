#pragma once
// Trajectory metrics of SPEC §7 (HaPTIC's Table 3): GA-MPJPE, FA-MPJPE, PA-MPJPE and ACC-NORM
// on clips of a sequence, plus PCK of 2D keypoints against ground-truth boxes.
//
// Per clip, over the frames valid in both prediction and ground truth:
//   GA-MPJPE  mean joint error after one similarity fitted on all joints of all valid frames;
//   FA-MPJPE  the same with the similarity fitted on the first valid frame's joints only;
//   PA-MPJPE  mean over frames of the error after a similarity fitted on that frame alone;
//   ACC-NORM  mean over joints and frames t of |a_pred - a_true|, a = x[t-1] - 2x[t] + x[t+1]
//             (per frame squared) on the GA-aligned prediction, for every t whose three frames
//             are all valid; undefined for a clip without such a t;
//   W-MPJPE   (when both give world joints, issue 18) the GA-MPJPE of the world-frame joints:
//             one similarity fitted on all world joints of the clip's valid frames, then the
//             mean joint error, so camera motion the prediction got wrong counts against it;
//   PCK@a     fraction of labelled keypoints (confidence > 0) of valid frames whose 2D error is
//             below a times the longest side of that frame's ground-truth box.
// A clip with fewer than 2 valid frames is skipped (counted, no metric). A track's value and the
// overall value are means over the clips where the metric is defined, all clips weighing the
// same (so the overall value is the mean over all clips of all tracks).
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace haptic::metrics {

// T frames of J joints, row-major (T, J, 3), metres. `valid` is empty (all valid) or has T
// entries; values of invalid frames are never read, so they may be NaN.
struct Trajectory {
  int64_t frames = 0;
  int64_t joints = 0;
  std::vector<double> xyz;
  std::vector<uint8_t> valid;
};

// 2D keypoints (T, J, 2) in pixels; `confidence` (T, J) empty means every point is labelled;
// `boxes` (T, 4) as x1, y1, x2, y2 is needed for the ground truth only.
struct Keypoints2D {
  std::vector<double> uv;
  std::vector<double> confidence;
  std::vector<double> boxes;
};

struct ClipRange {
  int64_t begin = 0;
  int64_t end = 0;  // one past the last frame
};

// Clips of `clip_length` (>= 2) frames; a sequence shorter than that is one clip; the last clip
// holds the remaining frames when they are at least 2, else the one remaining frame joins the
// previous clip. No frames, no clips.
std::vector<ClipRange> split_clips(int64_t frames, int64_t clip_length);

inline const std::vector<double>& pck_thresholds() {
  static const std::vector<double> t = {0.05, 0.1, 0.15};
  return t;
}

inline constexpr const char* kGa = "GA-MPJPE";
inline constexpr const char* kFa = "FA-MPJPE";
inline constexpr const char* kPa = "PA-MPJPE";
inline constexpr const char* kAcc = "ACC-NORM";
inline constexpr const char* kW = "W-MPJPE";
std::string pck_name(double threshold);  // "PCK@0.05"

// One clip's values; lengths in metres, PCK as a fraction in [0, 1].
struct ClipMetrics {
  ClipRange range;
  int64_t valid_frames = 0;
  std::map<std::string, double> values;  // a metric undefined for the clip is absent
};

struct TrackMetrics {
  std::vector<ClipMetrics> clips;  // evaluated clips only
  int64_t skipped_clips = 0;
  bool has_pck = false;
  bool has_world = false;
};

struct EvalOptions {
  int64_t clip_length = 60;
};

// Prediction and ground truth must agree in frames and joints (std::invalid_argument if not).
// PCK is computed when both `pred_2d` and `gt_2d` are given, W-MPJPE when both `pred_world` and
// `gt_world` are (same frames and joints; their own `valid` is ignored: the camera-frame
// trajectories' masks choose the frames).
TrackMetrics evaluate_track(const Trajectory& pred, const Trajectory& gt, const EvalOptions& opt,
                            const Keypoints2D* pred_2d = nullptr, const Keypoints2D* gt_2d = nullptr,
                            const Trajectory* pred_world = nullptr, const Trajectory* gt_world = nullptr);

struct Summary {
  int64_t clips = 0;
  int64_t skipped_clips = 0;
  // Mean over the clips where each metric is defined, lengths multiplied by `length_scale`;
  // nullopt where no clip defines it. Keys: the four trajectory metrics, W-MPJPE when any track
  // has world joints, and PCK when any track has it.
  std::map<std::string, std::optional<double>> means;
};

Summary summarize(const std::vector<const TrackMetrics*>& tracks, double length_scale);

// Metric names in report order for a summary (camera-frame trajectory metrics, W-MPJPE, PCK).
std::vector<std::string> metric_order(bool with_pck, bool with_world = false);

}  // namespace haptic::metrics
