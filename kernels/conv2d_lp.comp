#version 450
// TFLite CONV_2D for CPU Vulkan devices (lavapipe): y (N, OH, OW, O) = epilogue(conv(x (N, H, W,
// I), w (O, KH, KW, I) fp16)). As kernels/matmul_lp.comp: lavapipe runs consecutive invocations
// along x as one SIMD vector and pays per lane and per load instruction, so each invocation
// keeps a TM×TN block of sums (TM consecutive output pixels, TN output channels lx apart, so
// neighbouring lanes read neighbouring filter rows) and, with VEC4 (I % 4 == 0), every load is
// a vec4 along the input channels (fp16: uvec2 = 4 halves). Without VEC4 (the 3-channel stems,
// odd channel counts) loads are scalar. Padded taps (TFLite SAME: PT/PL before, the rest
// after) read zeros. No shared memory, no barriers.
//
// PIX turns the block around for few output channels (O < 128, where TN channels lx apart
// would leave most lanes idle): neighbouring lanes then take neighbouring blocks of TM pixels
// and each invocation TN consecutive channels, so the block stays TM×TN whatever O is.
//
// Epilogue: v = act(sum + bias); with a residual v = res_act(v + r); with PReLU
// v = v ≥ 0 ? v : alpha[o]·v.
#extension GL_GOOGLE_include_directive : require
#include "detector.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const int TM = 4;
layout(constant_id = 2) const int TN = 4;
layout(constant_id = 3) const bool HAS_BIAS = false;
layout(constant_id = 4) const int ACT = 0;
layout(constant_id = 5) const bool HAS_RES = false;
layout(constant_id = 6) const int RES_ACT = 0;
layout(constant_id = 7) const bool HAS_PRELU = false;
layout(constant_id = 8) const bool PIX = false;

// X and the fp16 filter are texel buffers (model/ops/conv.cpp binds them with in_texels):
// lavapipe gathers texel fetches where it loads storage buffers lane by lane (engine/pipeline.h).
// VEC4: RGBA32F pixels of 4 channels and RGBA16F filters (4 halves a texel); else R32F and R16F.
layout(binding = 0) uniform samplerBuffer X;
layout(binding = 1) uniform samplerBuffer W;
layout(std430, binding = 2) readonly buffer BB { float bias[]; };
layout(std430, binding = 3) readonly buffer AB { float alpha[]; };
layout(std430, binding = 4) readonly buffer RB { float R[]; };
layout(std430, binding = 5) writeonly buffer YB { float Y[]; };

layout(push_constant) uniform P {
  uint N, H, W, I, OH, OW, O, KH, KW, SH, SW, PT, PL;
} p;

#ifdef VEC4
vec4 x_at(uint q) { return texelFetch(X, int(q)); }
vec4 w_at(uint q) { return texelFetch(W, int(q)); }
#else
float x_at(uint e) { return texelFetch(X, int(e)).x; }
float w_at(uint e) { return texelFetch(W, int(e)).x; }
#endif

void main() {
  const uint lx = gl_WorkGroupSize.x;
  const uint M = p.N * p.OH * p.OW;
  const uint row = gl_WorkGroupID.y + gl_WorkGroupID.z * gl_NumWorkGroups.y;
  // Channels of this invocation: o0 + j·ostep.
  const uint ostep = PIX ? 1 : lx;
  const uint o0 = PIX ? row * TN : gl_WorkGroupID.x * lx * TN + gl_LocalInvocationID.x;
  const uint m0 = PIX ? gl_GlobalInvocationID.x * TM : row * TM;
  if (m0 >= M || o0 >= p.O) return;

#ifdef VEC4
  const uint IV = p.I >> 2;  // vec4 per pixel
#else
  const uint IV = p.I;
#endif
  const uint KROW = p.KH * p.KW * IV;  // one filter row, in loads

  float acc[TM][TN];
  int ih0[TM], iw0[TM];
  uint img[TM];
  for (int i = 0; i < TM; ++i) {
    uint m = min(m0 + i, M - 1);
    uint ow = m % p.OW, t = m / p.OW;
    uint oh = t % p.OH, n = t / p.OH;
    ih0[i] = int(oh * p.SH) - int(p.PT);
    iw0[i] = int(ow * p.SW) - int(p.PL);
    img[i] = n * p.H;
    for (int j = 0; j < TN; ++j) acc[i][j] = 0.0;
  }
  uint wr[TN];
  for (int j = 0; j < TN; ++j) wr[j] = min(o0 + j * ostep, p.O - 1) * KROW;

  for (uint kh = 0; kh < p.KH; ++kh)
    for (uint kw = 0; kw < p.KW; ++kw) {
      int xb[TM];
      for (int i = 0; i < TM; ++i) {
        int ih = ih0[i] + int(kh), iw = iw0[i] + int(kw);
        bool inside = ih >= 0 && ih < int(p.H) && iw >= 0 && iw < int(p.W);
        xb[i] = inside ? int(((img[i] + uint(ih)) * p.W + uint(iw)) * IV) : -1;
      }
      const uint tap = (kh * p.KW + kw) * IV;
      for (uint c = 0; c < IV; ++c) {
#ifdef VEC4
        vec4 xv[TM];
        for (int i = 0; i < TM; ++i) {
          if (xb[i] >= 0) xv[i] = x_at(uint(xb[i]) + c);
          else xv[i] = vec4(0.0);
        }
        for (int j = 0; j < TN; ++j) {
          vec4 wv = w_at(wr[j] + tap + c);
          for (int i = 0; i < TM; ++i)
            acc[i][j] = fma(xv[i].w, wv.w, fma(xv[i].z, wv.z, fma(xv[i].y, wv.y, fma(xv[i].x, wv.x, acc[i][j]))));
        }
#else
        float xv[TM];
        for (int i = 0; i < TM; ++i) {
          if (xb[i] >= 0) xv[i] = x_at(uint(xb[i]) + c);
          else xv[i] = 0.0;
        }
        for (int j = 0; j < TN; ++j) {
          float wv = w_at(wr[j] + tap + c);
          for (int i = 0; i < TM; ++i) acc[i][j] = fma(xv[i], wv, acc[i][j]);
        }
#endif
      }
    }

  for (int i = 0; i < TM; ++i) {
    uint m = m0 + i;
    if (m >= M) break;
    for (int j = 0; j < TN; ++j) {
      uint o = o0 + j * ostep;
      if (o >= p.O) break;
      float v = acc[i][j];
      if (HAS_BIAS) v += bias[o];
      v = haptic_act(v, ACT);
      if (HAS_RES) v = haptic_act(v + R[m * p.O + o], RES_ACT);
      if (HAS_PRELU) v = v >= 0.0 ? v : alpha[o] * v;
      Y[m * p.O + o] = v;
    }
  }
}
