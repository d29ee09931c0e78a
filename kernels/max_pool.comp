#version 450
// TFLite MAX_POOL_2D: the max over each KH×KW window (padded taps excluded), then act. One
// invocation per output pixel and channel group (VEC4: 4 channels), neighbouring invocations
// on neighbouring groups.
#extension GL_GOOGLE_include_directive : require
#include "detector.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const int ACT = 0;
#ifdef VEC4
#define VT vec4
#else
#define VT float
#endif
layout(std430, binding = 0) readonly buffer XB { VT X[]; };
layout(std430, binding = 1) writeonly buffer YB { VT Y[]; };
// CV: channel groups per pixel.
layout(push_constant) uniform P { uint N, H, W, CV, OH, OW, KH, KW, SH, SW, PT, PL; } p;

void main() {
  uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (i >= p.N * p.OH * p.OW * p.CV) return;
  uint cg = i % p.CV, t = i / p.CV;
  uint ow = t % p.OW; t /= p.OW;
  uint oh = t % p.OH, n = t / p.OH;
  VT m = VT(uintBitsToFloat(0xff800000u));  // −inf: every TFLite window holds a real tap
  for (uint kh = 0; kh < p.KH; ++kh) {
    int ih = int(oh * p.SH + kh) - int(p.PT);
    if (ih < 0 || ih >= int(p.H)) continue;
    for (uint kw = 0; kw < p.KW; ++kw) {
      int iw = int(ow * p.SW + kw) - int(p.PL);
      if (iw < 0 || iw >= int(p.W)) continue;
      m = max(m, X[((n * p.H + uint(ih)) * p.W + uint(iw)) * p.CV + cg]);
    }
  }
  Y[i] = haptic_act(m, ACT);
}
