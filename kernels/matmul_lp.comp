#version 450
// Y = act(X·Wᵀ + b) + R for CPU Vulkan devices (lavapipe), same push constants as matmul.comp
// (X and W as texel buffers, below). Lavapipe runs LANES consecutive invocations along x as one
// SIMD vector; a load's cost is per lane and per load instruction far more than per component,
// so here every load is a vec4 along K (fp16: 4 halves), and each invocation keeps a TM×TN block
// of sums so that one
// step of 4 k costs TM + TN loads for 4·TM·TN FMAs. (Subgroup broadcasts of a shared X chunk,
// measured, cost more than the loads they save.) Requires K, ldx and x_off multiples of 4,
// checked by model/ops/matmul.cpp; the K % 4 == 0 rule also keeps every W row 4-aligned.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(local_size_x_id = 0, local_size_y_id = 1) in;
layout(constant_id = 2) const int TM = 3;
layout(constant_id = 3) const int TN = 5;
layout(constant_id = 4) const bool HAS_BIAS = false;
layout(constant_id = 5) const int ACT = 0;  // 0 none, 1 exact GELU
layout(constant_id = 6) const bool HAS_RES = false;

// X and W are read as texel buffers (model/ops/matmul.cpp binds them with in_texels): lavapipe
// gathers a texel fetch at per-lane addresses in one go where it loads a storage buffer lane by
// lane, ~10x the cost (engine/pipeline.h). fp16 weights are RGBA16F texels: the fetch converts.
layout(binding = 0) uniform samplerBuffer X4;
layout(binding = 1) uniform samplerBuffer W4;
layout(std430, binding = 2) readonly buffer BB { float bias[]; };
layout(std430, binding = 3) readonly buffer RB { float R[]; };
layout(std430, binding = 4) writeonly buffer YB { float Y[]; };

layout(push_constant) uniform P {
  uint M, N, K;
  uint x_off, w_off, y_off, r_off;
  uint ldx, ldy;
} p;

vec4 w4_at(uint q) { return texelFetch(W4, int(q)); }

void main() {
  uint n0 = (gl_WorkGroupID.x * gl_WorkGroupSize.x) * TN + gl_LocalInvocationID.x;
  uint m0 = (gl_WorkGroupID.y * gl_WorkGroupSize.y + gl_LocalInvocationID.y) * TM;
  if (m0 >= p.M || n0 >= p.N) return;
  // Columns n0 + j·lx: neighbouring lanes take neighbouring rows of W.
  const uint lx = gl_WorkGroupSize.x;

  float acc[TM][TN];
  uint xr[TM];
  uint wr[TN];
  for (int i = 0; i < TM; ++i) {
    xr[i] = (p.x_off + min(m0 + i, p.M - 1) * p.ldx) >> 2;
    for (int j = 0; j < TN; ++j) acc[i][j] = 0.0;
  }
  for (int j = 0; j < TN; ++j) wr[j] = (p.w_off + min(n0 + j * lx, p.N - 1) * p.K) >> 2;

  const uint K4 = p.K >> 2;
  for (uint k = 0; k < K4; ++k) {
    vec4 xv[TM];
    for (int i = 0; i < TM; ++i) xv[i] = texelFetch(X4, int(xr[i] + k));
    for (int j = 0; j < TN; ++j) {
      vec4 wv = w4_at(wr[j] + k);
      for (int i = 0; i < TM; ++i)
        acc[i][j] = fma(xv[i].w, wv.w, fma(xv[i].z, wv.z, fma(xv[i].y, wv.y, fma(xv[i].x, wv.x, acc[i][j]))));
    }
  }

  for (int i = 0; i < TM; ++i) {
    uint m = m0 + i;
    if (m >= p.M) break;
    for (int j = 0; j < TN; ++j) {
      uint n = n0 + j * lx;
      if (n >= p.N) break;
      float v = acc[i][j];
      if (HAS_BIAS) v += bias[n];
      if (ACT == 1) v = haptic_gelu(v);
      if (HAS_RES) v += R[p.r_off + m * p.ldy + n];
      Y[p.y_off + m * p.ldy + n] = v;
    }
  }
}
