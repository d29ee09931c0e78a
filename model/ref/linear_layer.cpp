#include "model/ref/linear_layer.h"

#include "model/ref/gemm_bf16.h"

namespace haptic::ref {

void to_bf16(Linear& l, int m_hint) {
  if (l.out <= 0 || l.in <= 0) return;
  l.bf16 = std::make_shared<const Bf16Weight>(l.w.data(), l.out, l.in, m_hint, bf16_gemm());
  FloatBuffer().swap(l.w);  // the float32 copy is no longer read: give its memory back
}

void apply(const Linear& l, const float* X, float* Y, int M, Act act, const float* R) {
  if (!l.bf16) {
    linear(X, l.w.data(), l.bias(), Y, M, l.out, l.in, act, R);
    return;
  }
  const GemmCall bf16 = [](const void* w, const float* x, float* y, int m, int n, int, float beta) {
    static_cast<const Bf16Weight*>(w)->gemm(x, static_cast<const Bf16Weight*>(w)->cols(), y, n, m, beta);
  };
  linear_with(bf16, l.bf16.get(), X, l.bias(), Y, M, l.out, l.in, act, R);
}

}  // namespace haptic::ref
