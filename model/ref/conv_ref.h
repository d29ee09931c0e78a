#pragma once
// The CPU path of the detector graphs' operators (the MediaPipe Hands TFLite models), with
// TensorFlow Lite's semantics: float32 NHWC activations, weights as TFLite lays them out. These
// are the reference twins of the Vulkan kernels and the CPU backend itself.
//
// TFLite padding: SAME gives out = ceil(in / s) and pads total = max((out − 1)·s + k − in, 0)
// with total / 2 before and the rest (the extra row or column) after; VALID gives
// out = (in − k) / s + 1 and no padding. Padded taps read zeros (max-pool ignores them).
#include "model/io/tflite.h"

#include <cstddef>
#include <cstdint>

namespace haptic::ref {

struct Nhwc {
  int n = 1, h = 1, w = 1, c = 1;
  size_t size() const { return size_t(n) * h * w * c; }
  bool operator==(const Nhwc&) const = default;
};

// Output extent and leading padding of one spatial axis under TFLite's rule.
struct AxisPad {
  int out = 0, before = 0;
};
AxisPad tflite_axis(int in, int k, int stride, tflite::Padding p);

struct Window {
  int kh = 1, kw = 1, stride_h = 1, stride_w = 1;
  tflite::Padding padding = tflite::Padding::Valid;
  tflite::Activation act = tflite::Activation::None;
};

// y (N, OH, OW, O) = act(conv(x (N, H, W, I), w (O, KH, KW, I)) + bias (O) or 0).
void conv2d(const float* x, Nhwc xs, const float* w, const float* bias, float* y, Nhwc ys,
            const Window& win);
// Depthwise, multiplier 1: y (N, OH, OW, C) with w (1, KH, KW, C).
void depthwise_conv2d(const float* x, Nhwc xs, const float* w, const float* bias, float* y,
                      Nhwc ys, const Window& win);
// y = x ≥ 0 ? x : alpha[c]·x over `pixels` rows of `c` channels.
void prelu(const float* x, const float* alpha, float* y, size_t pixels, int c);
// y = act(a + b), n elements (same shapes; the models never broadcast an ADD).
void add(const float* a, const float* b, float* y, size_t n, tflite::Activation act);
// Max over each window (padded taps excluded); win.act applied after.
void max_pool2d(const float* x, Nhwc xs, float* y, Nhwc ys, const Window& win);
// Zero padding of an NHWC tensor: pads[d] = {before, after} for d = N, H, W, C.
void pad(const float* x, Nhwc xs, float* y, Nhwc ys, const int pads[4][2]);
// tf.image.resize bilinear as TFLite's RESIZE_BILINEAR computes it (align_corners,
// half_pixel_centers as the op's options say).
void resize_bilinear(const float* x, Nhwc xs, float* y, Nhwc ys, bool align_corners,
                     bool half_pixel_centers);
// Mean over H and W: y (N, C).
void mean_hw(const float* x, Nhwc xs, float* y);
// y (rows, O) = act(x (rows, I) · w (O, I)ᵀ + bias (O) or 0).
void fully_connected(const float* x, int rows, int in, const float* w, const float* bias,
                     float* y, int out, tflite::Activation act);
// y = 1 / (1 + e^−x), n elements.
void logistic(const float* x, float* y, size_t n);
// Concatenation along an axis: each input is (outer, inner_i) with the concatenated axis folded
// into inner_i; y is (outer, Σ inner_i).
void concat(const float* const* xs, const size_t* inner, int count, size_t outer, float* y);

}  // namespace haptic::ref
