#pragma once
// The network's window tensors to and from npz arrays, in the names and shapes of
// ../shared/fixtures/tiny_io.npz (SPEC §5 `haptic forward`).
#include "model/config.h"
#include "model/io/array.h"
#include "model/network_io.h"

#include <string>

namespace haptic {

// `img` and `orig_img`, float32 (B, T, 3, image_size, image_size), the same shape; T at most
// the frame table's length. Errors name `where` (the file), the field and the expected shape.
WindowInput window_from_arrays(const ArrayMap& in, const ModelConfig& c, const std::string& where);

// feat_crop, feat_full (N, C, gh, gw) when present, token_out (N, D), pred_hand_pose_6d
// (N, npose), global_orient (N, 1, 3, 3), hand_pose (N, J-1, 3, 3), betas (N, nbetas),
// pred_cam (N, 3), pred_depth (N, aux), pred_cam_t, full_cam_t (N, 3), and the hand-model
// outputs pred_vertices (N, V, 3), pred_keypoints_3d (N, K, 3), pred_keypoints_2d (N, K, 2)
// when present.
ArrayMap outputs_to_arrays(const NetOutputs& o, const ModelConfig& c);

}  // namespace haptic
