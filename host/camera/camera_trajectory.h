#pragma once
// Where the camera was at every frame of a run, in a world frame (issue 18): from given poses
// (TUM, COLMAP, JSON), estimated from the video (rotation only), or the identity (the official
// demo's cTw). Every world output of a run is derived from this one structure.
#include <Eigen/Core>

#include <string>
#include <vector>

namespace haptic {

struct CameraTrajectory {
  // Per frame: world -> camera (x_cam = R x_world + t), metres, OpenCV camera axes (x right,
  // y down, z forward), as the network's camera-space outputs.
  std::vector<Eigen::Matrix4d> cam_T_world;
  // Per frame: how well the pose is supported. Estimated: the rotation's inlier count from the
  // previous frame (frame 0: -1, it defines the world). Given poses: -1.
  std::vector<int> support;
  // Per frame: 1 where the pose was filled in (a gap of a given trajectory, or an estimate
  // that failed and repeats its neighbour), 0 where it was given or estimated.
  std::vector<unsigned char> filled;
  // False when only the rotation is known (estimated from the video): translation is zero.
  bool translation_known = true;
  // "identity", "tum", "colmap", "json" or "estimated", and the file it came from (if any).
  std::string source = "identity";
  std::string file;
};

}  // namespace haptic
