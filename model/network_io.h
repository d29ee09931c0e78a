#pragma once
// What a window of the network takes and gives, shared by the CPU and Vulkan backends.
#include "model/io/array.h"

#include <vector>

namespace haptic {

struct WindowInput {
  int B = 1;  // clips
  int T = 1;  // frames per clip
  // (B*T, 3, 256, 256) each, normalised; clip-major (row b*T + t). The network slices columns.
  std::vector<float> img;
  std::vector<float> orig_img;
};

struct NetOutputs {
  int N = 0;  // B*T
  std::vector<float> feat_crop, feat_full;  // (N, C, gh, gw), filled when asked for
  std::vector<float> token_out;             // (N, D)
  std::vector<float> pred_hand_pose_6d;     // (N, npose)
  std::vector<float> global_orient;         // (N, 1, 3, 3)
  std::vector<float> hand_pose;             // (N, J-1, 3, 3)
  std::vector<float> betas;                 // (N, nbetas)
  std::vector<float> pred_cam;              // (N, 3)
  std::vector<float> pred_depth;            // (N, aux_dim)
  std::vector<float> pred_cam_t;            // (N, 3)
  std::vector<float> full_cam_t;            // (N, 3)
  // With a hand model:
  std::vector<float> pred_vertices;         // (N, V, 3)
  std::vector<float> pred_keypoints_3d;     // (N, 21, 3)
  std::vector<float> pred_keypoints_2d;     // (N, 21, 2)
};

// pred_cam_t and full_cam_t from pred_cam and pred_depth (SPEC §1 "Cameras and depth"), shared
// by both backends. full_cam_t follows the official outputs recorded in the fixtures, which
// hold (s, tx, aux): the official code concatenates the first two camera values with the
// depth (SPEC §1 writes (tx, ty, aux)).
void fill_camera_translations(NetOutputs& out, float focal_length, int image_size, int aux_dim);

// The ViT's tokens (N, L, C) as the official feature maps (N, C, gh, gw), L = gh·gw.
std::vector<float> tokens_to_feature_maps(const float* tokens, int N, int L, int C);

// pred_keypoints_2d from pred_keypoints_3d and pred_cam_t: f'·(X + t)/(Z + tz) with
// f' = focal / image_size, principal point 0 (normalised crop units).
void fill_keypoints_2d(NetOutputs& out, float focal_length, int image_size);

}  // namespace haptic
