#version 450
// TFLite DEPTHWISE_CONV_2D (multiplier 1): y (N, OH, OW, C) = epilogue(Σ x·w), w (1, KH, KW, C)
// fp16. An invocation computes TP consecutive output pixels of one row for one channel group
// (VEC4: 4 channels, a vec4 per load; else 1), neighbouring invocations taking neighbouring
// groups (adjacent addresses). Each input row a window touches is loaded once into registers,
// (TP − 1)·SW + KW columns, and reused by every tap and pixel, so on CPU devices (lavapipe,
// which pays per lane and per load) a tap costs far less than a load; GPUs run it with TP 1.
// Padded taps read zeros. No shared memory. Epilogue as kernels/conv2d_lp.comp.
#extension GL_GOOGLE_include_directive : require
#include "detector.glsl"

layout(local_size_x_id = 0, local_size_y_id = 9) in;
layout(constant_id = 1) const int TP = 1;
layout(constant_id = 2) const int KW = 3;
layout(constant_id = 3) const int SW = 1;
layout(constant_id = 4) const bool HAS_BIAS = false;
layout(constant_id = 5) const int ACT = 0;
layout(constant_id = 6) const bool HAS_RES = false;
layout(constant_id = 7) const int RES_ACT = 0;
layout(constant_id = 8) const bool HAS_PRELU = false;
const int XW = (TP - 1) * SW + KW;

#ifdef VEC4
#define VT vec4
layout(std430, binding = 0) readonly buffer XB { vec4 X[]; };
layout(std430, binding = 1) readonly buffer WB { uvec2 Wt[]; };
layout(std430, binding = 2) readonly buffer BB { vec4 bias[]; };
layout(std430, binding = 3) readonly buffer AB { vec4 alpha[]; };
layout(std430, binding = 4) readonly buffer RB { vec4 R[]; };
layout(std430, binding = 5) writeonly buffer YB { vec4 Y[]; };
VT w_at(uint q) {
  uvec2 u = Wt[q];
  return vec4(unpackHalf2x16(u.x), unpackHalf2x16(u.y));
}
#else
#define VT float
layout(std430, binding = 0) readonly buffer XB { float X[]; };
layout(std430, binding = 1) readonly buffer WB { uint Wt[]; };
layout(std430, binding = 2) readonly buffer BB { float bias[]; };
layout(std430, binding = 3) readonly buffer AB { float alpha[]; };
layout(std430, binding = 4) readonly buffer RB { float R[]; };
layout(std430, binding = 5) writeonly buffer YB { float Y[]; };
VT w_at(uint e) {
  vec2 h = unpackHalf2x16(Wt[e >> 1]);
  return (e & 1u) == 0u ? h.x : h.y;
}
#endif

// CV: channel groups per pixel (C / 4 with VEC4, else C).
layout(push_constant) uniform P {
  uint N, H, W, CV, OH, OW, KH, SH, PT, PL;
} p;

void main() {
  const uint cg = gl_GlobalInvocationID.x;
  if (cg >= p.CV) return;
  const uint blocks_w = (p.OW + TP - 1) / TP;
  // Pixel blocks along y (LY per workgroup, more groups past the y limit in z).
  const uint blk = (gl_WorkGroupID.y + gl_WorkGroupID.z * gl_NumWorkGroups.y) * gl_WorkGroupSize.y +
                   gl_LocalInvocationID.y;
  if (blk >= p.N * p.OH * blocks_w) return;
  const uint ow0 = (blk % blocks_w) * TP, t = blk / blocks_w;
  const uint oh = t % p.OH, n = t / p.OH;
  const int iw0 = int(ow0 * SW) - int(p.PL);

  VT acc[TP];
  for (int q = 0; q < TP; ++q) acc[q] = VT(0.0);
  for (uint kh = 0; kh < p.KH; ++kh) {
    int ih = int(oh * p.SH + kh) - int(p.PT);
    if (ih < 0 || ih >= int(p.H)) continue;
    const uint row = (n * p.H + uint(ih)) * p.W;
    VT xr[XW];
    for (int q = 0; q < XW; ++q) {
      int iw = iw0 + q;
      if (iw >= 0 && iw < int(p.W)) xr[q] = X[(row + uint(iw)) * p.CV + cg];
      else xr[q] = VT(0.0);
    }
    for (int kw = 0; kw < KW; ++kw) {
      VT wv = w_at((kh * KW + kw) * p.CV + cg);
      for (int q = 0; q < TP; ++q) acc[q] = fma(xr[q * SW + kw], wv, acc[q]);
    }
  }

  VT b = HAS_BIAS ? bias[cg] : VT(0.0);
  VT a = HAS_PRELU ? alpha[cg] : VT(0.0);
  for (int q = 0; q < TP; ++q) {
    uint ow = ow0 + q;
    if (ow >= p.OW) break;
    uint y = ((n * p.OH + oh) * p.OW + ow) * p.CV + cg;
    VT v = haptic_act(acc[q] + b, ACT);
    if (HAS_RES) v = haptic_act(v + R[y], RES_ACT);
    if (HAS_PRELU) v = haptic_prelu(v, a);
    Y[y] = v;
  }
}
