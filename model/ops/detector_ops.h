#pragma once
// Recording of the detector graphs' operators (the MediaPipe Hands TFLite models, DETECTOR.md
// §2) onto a hvk::Recorder: float32 NHWC activations, fp16 weights in TFLite's layouts (halves
// packed two per uint, as ops::linear takes them). CPU twins with TFLite semantics:
// model/ref/conv_ref.h. Convolutions are shaped per device like the matmuls: on CPU devices
// (lavapipe) register blocks vectorised along channels without shared memory; on GPUs the
// conv is an implicit GEMM in shared-memory tiles.
#include "model/ops/ops.h"
#include "model/ref/conv_ref.h"

#include <cstdint>

namespace haptic::ops {

using tflite::Activation;

// What a convolution may fuse after its sum, in this order:
//   v = act(sum + bias);  v = res_act(v + res) with a residual;  v = prelu(v, alpha) with alpha.
// (The palm model's CONV → ADD → PRELU and the landmark model's CONV → ADD become one dispatch.)
struct Epilogue {
  Slice bias;                               // (O) or empty
  Activation act = Activation::None;
  Slice res;                                // same shape as y, or empty
  Activation res_act = Activation::None;
  Slice alpha;                              // (O) PReLU slopes, or empty
};

// Auto: Lanes on CPU devices, Tiled elsewhere; forcing one lets tests run both anywhere. For a
// depthwise conv (no GEMM) Tiled means the GPU shape: one pixel per invocation, 64 channel
// groups per workgroup; Lanes: up to 16 pixels per invocation, 8 × 8 invocations.
enum class ConvKernel { Auto, Lanes, Tiled };
ConvKernel conv_family(const hvk::DeviceInfo& d, ConvKernel requested);

struct Conv2D {
  Slice x; ref::Nhwc xs;
  Slice w;                                  // fp16 (O, KH, KW, I)
  Slice y; ref::Nhwc ys;                    // ys must be what tflite_axis gives
  ref::Window win;                          // win.act is ignored: ep.act applies
  Epilogue ep;
  ConvKernel kernel = ConvKernel::Auto;
};
void conv2d(Gpu& g, const Conv2D& a, const char* label = "conv2d");

struct Depthwise {
  Slice x; ref::Nhwc xs;
  Slice w;                                  // fp16 (1, KH, KW, C)
  Slice y; ref::Nhwc ys;
  ref::Window win;
  Epilogue ep;
  ConvKernel kernel = ConvKernel::Auto;
};
void depthwise_conv2d(Gpu& g, const Depthwise& a, const char* label = "depthwise");

// y = x ≥ 0 ? x : alpha[c]·x over `pixels` rows of c channels.
void prelu(Gpu& g, const Slice& x, const Slice& alpha, const Slice& y, size_t pixels, int c,
           const char* label = "prelu");
// y = act(a + b), n elements.
void add_act(Gpu& g, const Slice& a, const Slice& b, const Slice& y, size_t n, Activation act,
             const char* label = "add");
// y = act(x), n elements (a FULLY_CONNECTED's fused activation).
void activation(Gpu& g, const Slice& x, const Slice& y, size_t n, Activation act,
                const char* label = "activation");
// y = 1 / (1 + e^−x), n elements.
void logistic(Gpu& g, const Slice& x, const Slice& y, size_t n, const char* label = "logistic");
// Max over each window (padded taps excluded), then win.act.
void max_pool2d(Gpu& g, const Slice& x, ref::Nhwc xs, const Slice& y, ref::Nhwc ys,
                const ref::Window& win, const char* label = "max_pool");
// Zero padding: pads[d] = {before, after} for d = N, H, W, C; ys = xs + pads.
void pad(Gpu& g, const Slice& x, ref::Nhwc xs, const Slice& y, ref::Nhwc ys, const int pads[4][2],
         const char* label = "pad");
void resize_bilinear(Gpu& g, const Slice& x, ref::Nhwc xs, const Slice& y, ref::Nhwc ys,
                     bool align_corners, bool half_pixel_centers, const char* label = "resize");
// y (N, C) = mean over H, W.
void mean_hw(Gpu& g, const Slice& x, ref::Nhwc xs, const Slice& y, const char* label = "mean");
// One input of a concatenation: x (outer, inner) into columns [off, off + inner) of
// y (outer, ldy). A concatenation is one call per input.
void concat_part(Gpu& g, const Slice& x, size_t outer, size_t inner, const Slice& y, size_t ldy,
                 size_t off, const char* label = "concat");

}  // namespace haptic::ops
