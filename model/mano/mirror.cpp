#include "model/mano/mirror.h"

#include <utility>

namespace haptic {

void mirror_points_x(float* xyz, int64_t n) {
  for (int64_t i = 0; i < n; ++i) xyz[3 * i] = -xyz[3 * i];
}

void mirror_points_x(std::vector<float>& xyz) {
  mirror_points_x(xyz.data(), static_cast<int64_t>(xyz.size() / 3));
}

void reverse_winding(int32_t* faces, int64_t F) {
  for (int64_t t = 0; t < F; ++t) std::swap(faces[3 * t + 1], faces[3 * t + 2]);
}

void reverse_winding(int64_t* faces, int64_t F) {
  for (int64_t t = 0; t < F; ++t) std::swap(faces[3 * t + 1], faces[3 * t + 2]);
}

}  // namespace haptic
