#pragma once
// The detector CPU path's depthwise convolution (multiplier 1, TFLite SAME/VALID padding) with
// the fused epilogue: four output pixels × one packet of channels held in registers over all
// KH×KW taps (one filter load feeds four FMAs), borders and channel tails by the same sums
// with bounds checks; output rows split over the thread pool (cpu_pool.h).
#include "model/detector/gemm_epilogue.h"
#include "model/ref/conv_ref.h"

namespace haptic::detector {

// y (N, OH, OW, C) = epilogue(depthwise(x (N, H, W, C), w (1, KH, KW, C))); e.bias seeds the
// sums. y must not overlap x or the residual.
void depthwise_conv(const float* x, ref::Nhwc xs, const float* w, ref::Nhwc ys,
                    const ref::Window& win, float* y, const Epilogue& e);

}  // namespace haptic::detector
