#pragma once
// One hand track's results over a whole video, in camera space (and the camera's poses that put
// them in the world frame), as `haptic run` writes them
// (SPEC §5). For a left hand every camera-space array is already mirrored back and the faces'
// winding reversed.
#include "host/boxes_file.h"

#include <cstdint>
#include <string>
#include <vector>

namespace haptic {

struct TrackResult {
  std::string id;
  bool left = false;
  int frames = 0;                     // T
  int V = 0, K = 0;                   // vertices, output joints (21)
  std::vector<uint8_t> valid;         // (T) 1 where the frame has a result
  std::vector<uint8_t> interpolated;  // (T) 1 where the box was filled in from neighbours
  std::vector<float> boxes;           // (T, 4) tight boxes after gap filling, pixels
  std::vector<float> global_orient;   // (T, 3, 3)
  std::vector<float> hand_pose;       // (T, 15, 3, 3)
  std::vector<float> betas;           // (T, 10)
  std::vector<float> pred_cam;        // (T, 3)
  std::vector<float> depth;           // (T) after chaining
  std::vector<float> transl;          // (T, 3) camera-space translation
  std::vector<float> joints;          // (T, K, 3) camera space, metres, OpenPose order
  std::vector<float> vertices;        // (T, V, 3) camera space, metres
  std::vector<float> keypoints_2d;    // (T, K, 2) pixels
  std::vector<int64_t> faces;         // (F, 3)
  Intrinsics intr;
  // (T, 4, 4) row-major: the run's world -> camera pose per frame (metres, OpenCV camera axes),
  // copied from its CameraTrajectory; empty: the identity (world = camera). The world arrays
  // (world_joints, world_vertices, world_transl) are derived from it and the camera-space
  // arrays wherever they are written (host/camera/world_frame.h), so they cannot disagree.
  std::vector<double> cam_T_world;
  std::string camera_source = "identity";  // CameraTrajectory::source
};

}  // namespace haptic
