#pragma once
// The camera's rotation from the video itself (issue 18, `--camera-motion estimate`): background
// corners tracked frame to frame (pyramidal Lucas-Kanade, hand boxes dilated and masked out),
// a rotation-only model x2 ~ K R K^-1 x1 fitted by RANSAC with the known intrinsics, refined
// over a sliding window (Ceres, robust loss) and chained into cam_T_world with frame 0 as the
// world. Translation stays zero (translation_known = false).
#include "host/boxes_file.h"
#include "host/camera/camera_trajectory.h"

#include <string>
#include <vector>

namespace haptic {

struct RotationEstimateOptions {
  float box_margin = 0.25f;  // each hand box grown by this fraction of its size on every side
  int max_corners = 400;
  int window = 8;            // frames refined together
  bool quiet = true;
};

// hand_boxes[frame]: the boxes (pixels, x1 y1 x2 y2) to keep out of the background, any number
// per frame (may be empty). Reads the video from its first frame.
CameraTrajectory estimate_camera_rotation(const std::string& video_path, const Intrinsics& intr,
                                          const std::vector<std::vector<Box>>& hand_boxes,
                                          const RotationEstimateOptions& opts = {});

}  // namespace haptic
