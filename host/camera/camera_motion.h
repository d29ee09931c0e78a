#pragma once
// `haptic run --camera-motion estimate`: the camera's rotation from the video itself, as the
// run's camera provider (CameraInput::provider), so it reaches every world output through the
// same checked slot as a pose file.
#include "host/camera/rotation_estimate.h"
#include "host/run_pipeline.h"

#include <functional>

namespace haptic {

// The provider masks every planned track's boxes (gaps filled, so a hand the detector lost for
// a frame is still kept out of the background) and decodes the video once more. Its warnings
// (frames that failed and repeat their neighbour's rotation) go to stderr unless opts.quiet.
std::function<CameraTrajectory(const VideoPlan&, const RunOptions&)> estimated_camera_provider(
    RotationEstimateOptions ro = {});

// The planned tracks' boxes per frame (every frame of every kept track).
std::vector<std::vector<Box>> plan_boxes_per_frame(const VideoPlan& plan);

}  // namespace haptic
