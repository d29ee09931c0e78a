#pragma once
// The world frame of a run (issue 18): every world output is the camera-space output moved by
// the inverse of that frame's cam_T_world, x_world = R^T (x_cam - t). With no camera poses the
// trajectory is the identity, so the world outputs equal the camera ones (every run has a world
// frame, and readers need not special-case runs without poses).
#include "host/camera/camera_trajectory.h"
#include "host/outputs/track_result.h"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace haptic {

// `frames` identity poses, source "identity".
CameraTrajectory identity_trajectory(int64_t frames);

// Throws InputError naming `where` unless the trajectory has one finite rigid pose (rotation
// orthonormal within 1e-6, last row 0 0 0 1) per frame and support/filled sized to match.
// A provider (a pose file, the estimator) already gives rigid poses; this guards the slot.
void check_camera_trajectory(const CameraTrajectory& c, int64_t frames, const std::string& where);

// Whether any frame's pose differs from frame 0's (beyond 1e-12 per entry): a still camera's
// world view would repeat the camera view.
bool camera_moves(const CameraTrajectory& c);

// The same for a track's cam_T_world (false when it has none).
bool track_camera_moves(const TrackResult& t);

Eigen::Matrix4d invert_rigid(const Eigen::Matrix4d& m);

// (T, 4, 4) row-major, as TrackResult::cam_T_world holds it.
std::vector<double> flatten_poses(const CameraTrajectory& c);

// Frame f's world -> camera pose of a track (the identity when it has none).
Eigen::Matrix4d track_cam_T_world(const TrackResult& t, int f);

// Camera-space points (T, n, 3) of track `t` (its joints, vertices or transl) in the world frame,
// computed in double and rounded once to float.
std::vector<float> world_points(const TrackResult& t, const std::vector<float>& cam, size_t n);

// The same for one frame's n points.
void to_world(const Eigen::Matrix4d& cam_T_world, const float* cam, size_t n, float* out);

}  // namespace haptic
