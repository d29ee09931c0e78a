#version 450
// TFLite CONV_2D for GPUs as an implicit GEMM: Y (M = N·OH·OW, O) = X̂ (M, K = KH·KW·I) ·
// Wᵀ (O, K) with X̂ the patches of x gathered on the fly (k = (kh·KW + kw)·I + i, the filter's
// own layout, so W rows are K-contiguous) and padded taps zero. The tiling is
// kernels/matmul_tiled.comp's: 16×16 invocations compute a 64×64 tile of Y, K advancing in
// slabs of 16 staged in shared memory, a 4×4 register block each. fp16 weights are widened on
// the way into shared memory; sums are float32. Same bindings, push constants and epilogue as
// kernels/conv2d_lp.comp.
#extension GL_GOOGLE_include_directive : require
#include "detector.glsl"

layout(local_size_x = 16, local_size_y = 16) in;
layout(constant_id = 3) const bool HAS_BIAS = false;
layout(constant_id = 4) const int ACT = 0;
layout(constant_id = 5) const bool HAS_RES = false;
layout(constant_id = 6) const int RES_ACT = 0;
layout(constant_id = 7) const bool HAS_PRELU = false;

const uint BM = 64, BN = 64, BK = 16, T = 4;

layout(std430, binding = 0) readonly buffer XB { float X[]; };
layout(std430, binding = 1) readonly buffer WB { uint W[]; };  // 2 halves
layout(std430, binding = 2) readonly buffer BB { float bias[]; };
layout(std430, binding = 3) readonly buffer AB { float alpha[]; };
layout(std430, binding = 4) readonly buffer RB { float R[]; };
layout(std430, binding = 5) writeonly buffer YB { float Y[]; };

layout(push_constant) uniform P {
  uint N, H, W, I, OH, OW, O, KH, KW, SH, SW, PT, PL;
} p;

shared float xs[BK][BM + 1];
shared float ws[BK][BN + 1];

float w_at(uint e) {
  vec2 h = unpackHalf2x16(W[e >> 1]);
  return (e & 1u) == 0u ? h.x : h.y;
}

// Element (m, k) of the patch matrix.
float x_at(uint m, uint k) {
  uint i = k % p.I, t = k / p.I;
  uint kw = t % p.KW, kh = t / p.KW;
  uint ow = m % p.OW, u = m / p.OW;
  uint oh = u % p.OH, n = u / p.OH;
  int ih = int(oh * p.SH + kh) - int(p.PT), iw = int(ow * p.SW + kw) - int(p.PL);
  if (ih < 0 || ih >= int(p.H) || iw < 0 || iw >= int(p.W)) return 0.0;
  return X[((n * p.H + uint(ih)) * p.W + uint(iw)) * p.I + i];
}

void main() {
  const uint M = p.N * p.OH * p.OW, K = p.KH * p.KW * p.I;
  const uint tx = gl_LocalInvocationID.x, ty = gl_LocalInvocationID.y;
  const uint tid = ty * 16 + tx;
  const uint bm = gl_WorkGroupID.y * BM, bn = gl_WorkGroupID.x * BN;

  float acc[T][T];
  for (uint i = 0; i < T; ++i)
    for (uint j = 0; j < T; ++j) acc[i][j] = 0.0;

  for (uint k0 = 0; k0 < K; k0 += BK) {
    for (uint e = 0; e < 4; ++e) {
      uint idx = tid + e * 256;
      uint r = idx / BK, kk = idx % BK;
      uint k = k0 + kk;
      uint m = bm + r, n = bn + r;
      xs[kk][r] = (m < M && k < K) ? x_at(m, k) : 0.0;
      ws[kk][r] = (n < p.O && k < K) ? w_at(n * K + k) : 0.0;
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

  for (uint i = 0; i < T; ++i) {
    uint m = bm + ty + 16 * i;
    if (m >= M) break;
    for (uint j = 0; j < T; ++j) {
      uint o = bn + tx + 16 * j;
      if (o >= p.O) continue;
      float v = acc[i][j];
      if (HAS_BIAS) v += bias[o];
      v = haptic_act(v, ACT);
      if (HAS_RES) v = haptic_act(v + R[m * p.O + o], RES_ACT);
      if (HAS_PRELU) v = v >= 0.0 ? v : alpha[o] * v;
      Y[m * p.O + o] = v;
    }
  }
}
