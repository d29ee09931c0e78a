#include "model/detector/gemm_epilogue.h"

#include "model/detector/isa/detector_kernels.h"

namespace haptic::detector {

PackedWeights pack_weights(const float* w, int O, int K, int panel) {
  PackedWeights p;
  p.K = K, p.O = O, p.panel = panel;
  const int panels = (O + panel - 1) / panel;
  p.data.assign(size_t(panels) * K * panel, 0.f);
  for (int pn = 0; pn < panels; ++pn)
    for (int k = 0; k < K; ++k)
      for (int c = 0; c < panel; ++c) {
        const int o = pn * panel + c;
        p.data[(size_t(pn) * K + k) * panel + c] = o < O ? w[size_t(o) * K + k] : 0.f;
      }
  return p;
}

PackedWeights pack_weights(const float* w, int O, int K) {
  return pack_weights(w, O, K, detector_kernels().panel);
}

void gemm_epilogue(const float* X, size_t ldx, size_t M, const PackedWeights& W, float* Y,
                   const Epilogue& e) {
  detector_kernels().gemm_epilogue(X, ldx, M, W, Y, e);
}

void conv_epilogue(const float* x, ref::Nhwc xs, ref::Nhwc ys, const ref::Window& win,
                   const PackedWeights& W, float* y, const Epilogue& e) {
  detector_kernels().conv_epilogue(x, xs, ys, win, W, y, e);
}

}  // namespace haptic::detector
