#include "model/detector/depthwise_cpu.h"

#include "model/detector/isa/detector_kernels.h"

namespace haptic::detector {

void depthwise_conv(const float* x, ref::Nhwc xs, const float* w, ref::Nhwc ys,
                    const ref::Window& win, float* y, const Epilogue& e) {
  detector_kernels().depthwise_conv(x, xs, w, ys, win, y, e);
}

}  // namespace haptic::detector
