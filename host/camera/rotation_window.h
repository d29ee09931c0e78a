#pragma once
// Rotation-only bundle adjustment over a sliding window of frames: every background track seen
// at least twice in the window gets a world direction d, every free frame a rotation, and the
// angular reprojection |R_i d - b_i| of each observation (scaled to pixels by the focal
// length) is minimised with a Huber loss. Tracks that span several frames tie them together,
// so the chained frame-to-frame rotations drift less.
#include <Eigen/Core>

#include <vector>

namespace haptic {

struct BearingObs {
  int track = 0;
  Eigen::Vector3d b;  // unit bearing in the frame's camera axes
};

struct WindowRefineOptions {
  double focal_px = 1;   // scales the angular residual to pixels
  double huber_px = 1;   // residuals beyond this count linearly
  int max_iterations = 10;
};

// cam_R_world[i] for i in (first, last] is refined in place, except frames with frozen[i]; frame
// `first` is held fixed too (the window's gauge). obs[i]: frame i's inlier observations.
// Returns the number of observations used (0: nothing to refine).
int refine_rotation_window(std::vector<Eigen::Matrix3d>& cam_R_world, const std::vector<std::vector<BearingObs>>& obs,
                           const std::vector<unsigned char>& frozen, int first, int last,
                           const WindowRefineOptions& o);

}  // namespace haptic
