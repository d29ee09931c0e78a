#pragma once
// Left hands (SPEC §2): the network only sees right hands, so a left hand's camera-space points
// are mirrored back (x -> -x) and its triangles reversed, which keeps their normals outward.
#include <cstdint>
#include <vector>

namespace haptic {

// xyz holds n points (x, y, z); each x is negated in place.
void mirror_points_x(float* xyz, int64_t n);
void mirror_points_x(std::vector<float>& xyz);

// faces holds (F, 3) vertex ids; each triangle's winding is reversed in place (a, b, c) -> (a, c, b).
void reverse_winding(int32_t* faces, int64_t F);
void reverse_winding(int64_t* faces, int64_t F);
template <class I>
std::vector<I> reversed_winding(std::vector<I> faces) {
  reverse_winding(faces.data(), static_cast<int64_t>(faces.size() / 3));
  return faces;
}

}  // namespace haptic
