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

}  // namespace haptic
