#pragma once
// The camera's rotation from the video itself (issue 18, `--camera-motion estimate`): background
// corners tracked frame to frame (pyramidal Lucas-Kanade, hand boxes dilated and masked out),
// a rotation-only model x2 ~ K R K^-1 x1 fitted by RANSAC with the known intrinsics, refined
// over a sliding window (Ceres, robust loss) and chained into cam_T_world with frame 0 as the
// world. Translation stays zero (translation_known = false).
//
// Per frame: support = the RANSAC inliers between the frame and its reference (the previous
// frame, or after a failed frame the last good one, so a blank frame does not break the chain).
// A frame with fewer than min_inliers fails: it repeats the previous frame's rotation, filled =
// 1, and a warning names it. No lens distortion is modelled (the intrinsics are pinhole).
// The model assumes the background is far compared with how far the camera moves: a sideways
// shift s in front of a background at distance Z reads as a rotation of about s / Z radians.
#include "host/boxes_file.h"
#include "host/camera/camera_trajectory.h"

#include <string>
#include <vector>

namespace haptic {

struct RotationEstimateOptions {
  // Each hand box grown by this fraction of its size on every side: room for fingers that move
  // and boxes a little off. Kept small because it scales with the box: with near hands
  // (egocentric; the demo's hands at 0.45 of their distance) 0.25 left too few corners (8 of
  // 60 frames failed, 7 degrees off), 0.1 masks ~70% of the frame and the estimate held
  // (0.1 degrees mean).
  float box_margin = 0.1f;
  int max_corners = 400;
  int window = 8;            // frames refined together (1: no refinement, chained RANSAC only)
  // RANSAC inlier threshold in pixels, turned into an angle by the focal length (angle =
  // inlier_px / f). Lucas-Kanade on compressed video is good to ~0.3-0.5 px; 2 px keeps the
  // background's noise in and throws out what moves on its own (and near parallax).
  double inlier_px = 2.0;
  double huber_px = 1.0;     // the window refinement's robust loss: linear beyond ~2 sigma
  // Fewer: the frame failed, it repeats the previous rotation. Eight pairs that agree within
  // inlier_px on a rotation fixed by two of them do not happen by chance.
  int min_inliers = 8;
  bool quiet = true;         // false: print each warning to stderr as it happens
};

// hand_boxes[frame]: the boxes (pixels, x1 y1 x2 y2) to keep out of the background, any number
// per frame (may be empty). Either one entry per frame of the video, or no entries at all (no
// hands to mask). Reads the video from its first frame.
CameraTrajectory estimate_camera_rotation(const std::string& video_path, const Intrinsics& intr,
                                          const std::vector<std::vector<Box>>& hand_boxes,
                                          const RotationEstimateOptions& opts = {});

// The same, with what the run should report about it.
struct RotationEstimate {
  CameraTrajectory trajectory;
  std::vector<int> tracked;           // per frame: background points followed into it
  std::vector<std::string> warnings;  // one per failed (filled) frame, naming it
};
RotationEstimate estimate_camera_rotation_report(const std::string& video_path, const Intrinsics& intr,
                                                 const std::vector<std::vector<Box>>& hand_boxes,
                                                 const RotationEstimateOptions& opts = {});

}  // namespace haptic
