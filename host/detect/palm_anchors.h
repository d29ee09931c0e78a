#pragma once
// The 2016 SSD anchor centres of MediaPipe's palm detector (calculators/tflite/
// ssd_anchors_calculator.cc with the options of modules/palm_detection/palm_detection_cpu.pbtxt).
#include <vector>

namespace haptic::detect {

struct Anchor {
  float x = 0, y = 0;  // centre, normalised to the 192x192 input; width = height = 1
};

// num_layers 4, strides [8, 16, 16, 16], input 192x192, anchor offset 0.5, one aspect ratio 1.0
// plus the interpolated-scale anchor, fixed_anchor_size: consecutive layers with the same stride
// share one grid, so stride 8 gives 24x24 cells x 2 anchors (1152) and the three stride-16 layers
// 12x12 cells x 6 anchors (864), in the model's output order.
const std::vector<Anchor>& palm_anchors();

}  // namespace haptic::detect
