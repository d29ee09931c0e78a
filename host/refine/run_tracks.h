#pragma once
// The bridge between `haptic run`'s files and the refinement: a run folder's tracks read back
// into TrackResults, a track turned into the objective's input (in the network's frame: a left
// hand's translation mirrored back), and the refined poses turned into a TrackResult again,
// with vertices, joints and keypoints recomputed by the CPU MANO.
#include "host/outputs/track_result.h"
#include "host/refine/keypoints_file.h"
#include "host/refine/refine_objective.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace haptic::refine {

struct RunFolder {
  std::string dir;
  std::vector<TrackResult> tracks;
  nlohmann::json summary;  // the run's summary.json; null when there is none
};

// The tracks listed in DIR/summary.json, else every DIR/*.npz. Errors name the file and array.
RunFolder read_run_folder(const std::string& dir);
TrackResult read_track_npz(const std::string& path);

enum class BetasMode { TrackMean, PerFrame };

// The objective's input for a track: the prior from the run, the keypoints when given, and
// betas either averaged over the valid frames (one hand, one shape) or kept per frame.
TrackInput track_input(const TrackResult& run, const TrackKeypoints* kp, double confidence, BetasMode betas);

// `run` with the refined poses of `obj` (valid frames only; the others keep the run's values):
// rotations, betas, translation, depth (its z), vertices and joints from ref::ManoRef, and
// their reprojection. pred_cam and boxes stay as the network and the boxes gave them.
TrackResult refined_track(const TrackResult& run, const TrackInput& in, const TrackObjective& obj,
                          const ref::ManoRef& mano);

// Plain measures of a track's joints: the mean pixel distance of keypoints_2d to the observed
// keypoints, and the mean norm of the 3D joints' and 2D keypoints' second differences over
// three consecutive valid frames.
struct TrackStats {
  int points = 0;
  double keypoint_error_px = 0;
  double accel_3d_mm = 0;  // mm per frame²
  double accel_2d_px = 0;  // pixels per frame²
};
TrackStats track_stats(const TrackResult& t, const TrackKeypoints* kp, double confidence);

}  // namespace haptic::refine
