#include "host/detect/palm_anchors.h"

#include <cmath>

namespace haptic::detect {

namespace {

std::vector<Anchor> generate() {
  constexpr int kLayers = 4, kInput = 192;
  constexpr int kStrides[kLayers] = {8, 16, 16, 16};
  constexpr float kOffset = 0.5f;
  // One anchor for the single aspect ratio, one for interpolated_scale_aspect_ratio (1.0 > 0).
  constexpr int kPerLayer = 2;
  std::vector<Anchor> out;
  for (int layer = 0; layer < kLayers;) {
    int last = layer, per_cell = 0;
    while (last < kLayers && kStrides[last] == kStrides[layer]) per_cell += kPerLayer, ++last;
    const int cells = static_cast<int>(std::ceil(float(kInput) / float(kStrides[layer])));
    for (int y = 0; y < cells; ++y)
      for (int x = 0; x < cells; ++x)
        for (int a = 0; a < per_cell; ++a)
          out.push_back({(x + kOffset) / float(cells), (y + kOffset) / float(cells)});
    layer = last;
  }
  return out;
}

}  // namespace

const std::vector<Anchor>& palm_anchors() {
  static const std::vector<Anchor> anchors = generate();
  return anchors;
}

}  // namespace haptic::detect
