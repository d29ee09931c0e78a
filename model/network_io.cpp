#include "model/network_io.h"

namespace haptic {

void fill_camera_translations(NetOutputs& out, float focal_length, int image_size, int aux_dim) {
  const int N = out.N;
  out.pred_cam_t.resize(size_t(N) * 3);
  out.full_cam_t.resize(size_t(N) * 3);
  for (int n = 0; n < N; ++n) {
    const float* cam = out.pred_cam.data() + size_t(n) * 3;  // s, tx, ty
    // Weak perspective in the crop: depth 2f / (crop size · s), evaluated as the official
    // float32 code does.
    const float tz = 2.f * focal_length / (float(image_size) * cam[0] + 1e-9f);
    float* pc = out.pred_cam_t.data() + size_t(n) * 3;
    pc[0] = cam[1], pc[1] = cam[2], pc[2] = tz;
    float* fc = out.full_cam_t.data() + size_t(n) * 3;
    fc[0] = cam[0], fc[1] = cam[1], fc[2] = out.pred_depth[size_t(n) * aux_dim];
  }
}

std::vector<float> tokens_to_feature_maps(const float* src, int N, int L, int C) {
  std::vector<float> dst(size_t(N) * C * L);
  for (int n = 0; n < N; ++n)
    for (int l = 0; l < L; ++l)
      for (int ch = 0; ch < C; ++ch) dst[(size_t(n) * C + ch) * L + l] = src[(size_t(n) * L + l) * C + ch];
  return dst;
}

void fill_keypoints_2d(NetOutputs& out, float focal_length, int image_size) {
  const int N = out.N;
  if (N == 0 || out.pred_keypoints_3d.empty()) return;
  const size_t K = out.pred_keypoints_3d.size() / (size_t(N) * 3);
  const float f = focal_length / float(image_size);
  out.pred_keypoints_2d.resize(size_t(N) * K * 2);
  for (int n = 0; n < N; ++n) {
    const float* t = out.pred_cam_t.data() + size_t(n) * 3;
    for (size_t k = 0; k < K; ++k) {
      const float* X = out.pred_keypoints_3d.data() + (size_t(n) * K + k) * 3;
      const float z = X[2] + t[2];
      out.pred_keypoints_2d[(size_t(n) * K + k) * 2] = f * (X[0] + t[0]) / z;
      out.pred_keypoints_2d[(size_t(n) * K + k) * 2 + 1] = f * (X[1] + t[1]) / z;
    }
  }
}

}  // namespace haptic
