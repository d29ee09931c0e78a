#pragma once
// The demo scene's moving camera (issue 18): a yaw/pitch sweep and a small translation over a
// static textured wall, for testing the camera rotation estimate against a known truth. World =
// the first frame's camera (x right, y down, z forward, metres); the wall is the plane
// z = wall_distance, textured with random grey cells of two sizes so its junctions give corners
// to track. The hands keep the static demo's camera-space paths: they are the camera wearer's
// (egocentric), so they move with the camera while the wall moves against it.
#include "host/outputs/rasterizer.h"

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace haptic {

struct DemoCameraPath {
  double yaw_deg = 10, pitch_deg = 5;  // sweep amplitudes: yaw a full sine, pitch a half sine
  // The camera centre's travel over the video (metres, world axes), eased in and out. Against
  // the wall at wall_distance its sideways part shows as a rotation of about |shift| / distance
  // radians (0.2 degrees for the defaults): the rotation-only model's parallax bias.
  Eigen::Vector3d shift{0.025, -0.012, 0.02};
  double wall_distance = 8;
  // Scales the hands' camera-space paths: below 1 the hands come closer and fill more of the frame.
  double hand_distance = 1;
};

// World -> camera at frame t of `frames` (frame 0 is the identity).
Eigen::Matrix4d demo_camera_pose(const DemoCameraPath& path, int t, int frames);

// The wall seen through cam_T_world with the projection `proj` (perspective), BGR, w x h, each
// pixel the mean of 2 x 2 ray-cast samples (so the cell edges are anti-aliased as a camera's).
cv::Mat render_demo_wall(const DemoCameraPath& path, const Eigen::Matrix4d& cam_T_world, const Projection& proj,
                         int w, int h);

}  // namespace haptic
