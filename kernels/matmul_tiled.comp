#version 450
// Y = act(X·Wᵀ + b) + R for GPUs, same bindings and push constants as matmul.comp. A workgroup
// of 16×16 invocations computes a 64×64 tile of Y; K advances in slabs of 16 that the group
// stages in shared memory (both operands K-contiguous in global memory, so consecutive
// invocations load consecutive k: coalesced), then each invocation accumulates a 4×4 register
// block from shared memory. Edges of any M, N, K are zero-filled in the slabs. fp16 weights
// (WEIGHT_F16) are unpacked to float32 on the way into shared memory; sums are float32.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(local_size_x = 16, local_size_y = 16) in;
layout(constant_id = 4) const bool HAS_BIAS = false;
layout(constant_id = 5) const int ACT = 0;  // 0 none, 1 exact GELU
layout(constant_id = 6) const bool HAS_RES = false;

const uint BM = 64, BN = 64, BK = 16, T = 4;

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
  uint x_off, w_off, y_off, r_off;
  uint ldx, ldy;
} p;

// [k][row], padded by one to spread the column reads over banks.
shared float xs[BK][BM + 1];
shared float ws[BK][BN + 1];

float w_at(uint i) {
#ifdef WEIGHT_F16
  vec2 h = unpackHalf2x16(W[i >> 1]);
  return (i & 1u) == 0u ? h.x : h.y;
#else
  return W[i];
#endif
}

void main() {
  const uint tx = gl_LocalInvocationID.x, ty = gl_LocalInvocationID.y;
  const uint tid = ty * 16 + tx;
  const uint bm = gl_WorkGroupID.y * BM, bn = gl_WorkGroupID.x * BN;

  float acc[T][T];
  for (uint i = 0; i < T; ++i)
    for (uint j = 0; j < T; ++j) acc[i][j] = 0.0;

  for (uint k0 = 0; k0 < p.K; k0 += BK) {
    // 256 invocations fill 64×16 of each operand: 4 elements each, k fastest.
    for (uint e = 0; e < 4; ++e) {
      uint idx = tid + e * 256;
      uint r = idx / BK, kk = idx % BK;
      uint k = k0 + kk;
      uint m = bm + r, n = bn + r;
      xs[kk][r] = (m < p.M && k < p.K) ? X[p.x_off + m * p.ldx + k] : 0.0;
      ws[kk][r] = (n < p.N && k < p.K) ? w_at(p.w_off + n * p.K + k) : 0.0;
    }
    barrier();
    for (uint kk = 0; kk < BK; ++kk) {
      float xv[T], wv[T];
      for (uint i = 0; i < T; ++i) xv[i] = xs[kk][ty + 16 * i];
      for (uint j = 0; j < T; ++j) wv[j] = ws[kk][tx + 16 * j];
      for (uint i = 0; i < T; ++i)
        for (uint j = 0; j < T; ++j) acc[i][j] = fma(xv[i], wv[j], acc[i][j]);
    }
    barrier();
  }

  // Rows ty + 16·i and columns tx + 16·j: neighbouring invocations store neighbouring n.
  for (uint i = 0; i < T; ++i) {
    uint m = bm + ty + 16 * i;
    if (m >= p.M) break;
    for (uint j = 0; j < T; ++j) {
      uint n = bn + tx + 16 * j;
      if (n >= p.N) continue;
      float v = acc[i][j];
      if (HAS_BIAS) v += bias[n];
      if (ACT == 1) v = haptic_gelu(v);
      if (HAS_RES) v += R[p.r_off + m * p.ldy + n];
      Y[p.y_off + m * p.ldy + n] = v;
    }
  }
}
