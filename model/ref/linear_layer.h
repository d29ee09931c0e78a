#pragma once
// A Linear layer applied in its own precision: float32, or bf16 products (gemm_bf16.h) once
// to_bf16 has converted its weight. Bias, activation and residual stay float32 either way.
#include "model/ref/ops_ref.h"
#include "model/ref/ref_weights.h"

namespace haptic::ref {

// Converts the weight to bf16 once (the way bf16_gemm() picks), dropping its float32 copy.
// `m_hint`: the rows the layer usually multiplies (Bf16Weight).
void to_bf16(Linear& l, int m_hint);

// Y (M,out) = act(X (M,in)·Wᵀ + b) + R, as linear() (Y may alias R).
void apply(const Linear& l, const float* X, float* Y, int M, Act act = Act::None,
           const float* R = nullptr);

}  // namespace haptic::ref
