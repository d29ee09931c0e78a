#pragma once
// `haptic run` as a library: one video and its boxes in, per-track 4D trajectories and every
// output file out (SPEC §3-§5). The network is loaded by the caller, so `haptic batch` runs many
// videos on one loaded model.
#include "host/outputs/track_result.h"
#include "host/track_boxes.h"
#include "host/trajectory.h"
#include "model/network.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace haptic {

struct RunOptions {
  std::string video, boxes, out;
  Uplift uplift = Uplift::Haptic;
  IntrinsicsFlags intrinsics;
  float box_scale = 1.f;
  BoxSmoothing smoothing = BoxSmoothing::Official;
  int window = 0;            // T; 0: the weights' num_frames
  bool quiet = false;
  bool videos = true;        // overlay.mp4 and <id>_side.mp4
  nlohmann::json summary_extra;  // merged into summary.json (device, weights, ...)
};

struct StageTimes {
  double decode = 0, preprocess = 0, network = 0, uplift = 0, write = 0;
};

struct RunResult {
  std::vector<TrackResult> tracks;
  std::vector<std::string> skipped;  // warnings: tracks left out and why
  int64_t frames = 0;
  StageTimes times;
};

// Checks every input before computing anything (so bad input leaves no output), runs the
// network window by window, lifts to camera space and writes the files into opts.out.
RunResult run_video(const RunOptions& opts, Network& net, const ManoModel& mano);

// The same without writing files (tests, and callers that write elsewhere).
RunResult infer_video(const RunOptions& opts, Network& net, const ManoModel& mano);
void write_outputs(const RunOptions& opts, const RunResult& r, const std::string& device,
                   const std::string& backend);

}  // namespace haptic
