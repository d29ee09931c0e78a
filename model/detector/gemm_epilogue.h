#pragma once
// The detector CPU path's matrix product with its epilogue fused: Y (M, O) =
// prelu(post(act(X (M, K) · Wᵀ + bias) + residual)), for the graphs' 1x1 convolutions (X the
// pixels) and their im2col'd full convolutions. The detector's products are tall and thin
// (M up to 25 088 pixels, O and K from 2 to 1152), where a general BLAS spends much of its
// time packing and threading (measured here: OpenBLAS 13–30 GFLOP/s per core on these
// shapes); this kernel keeps a 6-row × 2-packet block of Y in registers over the whole K, with
// W packed once at load, applies the epilogue on the registers, and splits M over the
// detector's thread pool (cpu_pool.h). Written on Eigen's packet layer (never hand-picked
// intrinsics), compiled once per instruction-set level (AVX-512, AVX2+FMA, baseline SSE) and
// chosen at run time (isa/detector_kernels.h).
#include "model/io/tflite.h"
#include "model/ref/conv_ref.h"

#include <cstddef>
#include <vector>

namespace haptic::detector {

// What follows a sum: y = prelu(post(act(y + bias) + residual)); null / None where absent.
struct Epilogue {
  const float* bias = nullptr;      // (O)
  tflite::Activation act = tflite::Activation::None;
  const float* residual = nullptr;  // (M, O), the layout of Y
  tflite::Activation post = tflite::Activation::None;
  const float* alpha = nullptr;     // (O) PReLU slopes
};

// W (O, K) row-major (TFLite's conv / FC layout with the taps folded into K), repacked in
// column panels of the kernel's width, zero-padded.
struct PackedWeights {
  int K = 0, O = 0, panel = 0;
  std::vector<float> data;  // ceil(O / panel) panels of (K, panel)
};
// Packed for the kernels in use; the second form for a given panel width (a level's
// DetectorKernels::panel), which the kernels check.
PackedWeights pack_weights(const float* w, int O, int K);
PackedWeights pack_weights(const float* w, int O, int K, int panel);

// Y (M, O) with row stride O; X (M, K) with row stride ldx. Y must not overlap X or the
// residual.
void gemm_epilogue(const float* X, size_t ldx, size_t M, const PackedWeights& W, float* Y,
                   const Epilogue& e);

// A full KH×KW convolution (TFLite padding) as the same product on patches gathered per
// block of rows (implicit im2col: each task's patches stay in its cache, nothing the size of
// the whole im2col matrix is written). W packs the filter (O, KH, KW, I) as (O, KH·KW·I).
void conv_epilogue(const float* x, ref::Nhwc xs, ref::Nhwc ys, const ref::Window& win,
                   const PackedWeights& W, float* y, const Epilogue& e);

}  // namespace haptic::detector
