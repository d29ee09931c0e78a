#version 450
// Y = act(X·Wᵀ + b) + R, X (M,K), W (N,K) row-major as PyTorch stores Linear weights.
// Each invocation computes a TM×TN block in registers straight from global memory (no shared
// memory: barriers are what cost most on lavapipe, and GPU caches serve the reuse). Edges of
// any M, N, K are handled by clamping. With WEIGHT_F16, W holds IEEE halves packed two per
// uint (no 16-bit storage feature needed); accumulation is float32 in both variants.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(local_size_x_id = 0, local_size_y_id = 1) in;
layout(constant_id = 2) const int TM = 4;
layout(constant_id = 3) const int TN = 4;
layout(constant_id = 4) const bool HAS_BIAS = false;
layout(constant_id = 5) const int ACT = 0;  // 0 none, 1 exact GELU
layout(constant_id = 6) const bool HAS_RES = false;

layout(std430, binding = 0) readonly buffer XB { float X[]; };
#ifdef WEIGHT_F16
layout(std430, binding = 1) readonly buffer WB { uint W[]; };
#else
layout(std430, binding = 1) readonly buffer WB { float W[]; };
#endif
layout(std430, binding = 2) readonly buffer BB { float bias[]; };
layout(std430, binding = 3) readonly buffer RB { float R[]; };
layout(std430, binding = 4) writeonly buffer YB { float Y[]; };

layout(push_constant) uniform P {
  uint M, N, K;
  uint x_off, w_off, y_off, r_off;  // element offsets
  uint ldx, ldy;                    // row strides of X and Y/R (elements)
} p;

float w_at(uint i) {
#ifdef WEIGHT_F16
  uint word = W[i >> 1];
  vec2 h = unpackHalf2x16(word);
  return (i & 1u) == 0u ? h.x : h.y;
#else
  return W[i];
#endif
}

void main() {
  uint n0 = (gl_WorkGroupID.x * gl_WorkGroupSize.x + gl_LocalInvocationID.x) * TN;
  uint m0 = (gl_WorkGroupID.y * gl_WorkGroupSize.y + gl_LocalInvocationID.y) * TM;
  if (m0 >= p.M || n0 >= p.N) return;

  float acc[TM][TN];
  uint xr[TM];
  uint wr[TN];
  for (int i = 0; i < TM; ++i) {
    xr[i] = p.x_off + min(m0 + i, p.M - 1) * p.ldx;
    for (int j = 0; j < TN; ++j) acc[i][j] = 0.0;
  }
  for (int j = 0; j < TN; ++j) wr[j] = p.w_off + min(n0 + j, p.N - 1) * p.K;

  for (uint k = 0; k < p.K; ++k) {
    float xv[TM];
    float wv[TN];
    for (int i = 0; i < TM; ++i) xv[i] = X[xr[i] + k];
    for (int j = 0; j < TN; ++j) wv[j] = w_at(wr[j] + k);
    for (int i = 0; i < TM; ++i)
      for (int j = 0; j < TN; ++j) acc[i][j] = fma(xv[i], wv[j], acc[i][j]);
  }

  for (int i = 0; i < TM; ++i) {
    uint m = m0 + i;
    if (m >= p.M) break;
    for (int j = 0; j < TN; ++j) {
      uint n = n0 + j;
      if (n >= p.N) break;
      float v = acc[i][j];
      if (HAS_BIAS) v += bias[n];
      if (ACT == 1) v = haptic_gelu(v);
      if (HAS_RES) v += R[p.r_off + m * p.ldy + n];
      Y[p.y_off + m * p.ldy + n] = v;
    }
  }
}
