#version 450
// The detector graphs' elementwise operators over float buffers, a vec4 per invocation with
// VEC4 (n and c multiples of 4), else one float. OP 0 PRELU: y = x ≥ 0 ? x : alpha[i % c]·x;
// 1 ADD: y = act(a + b); 2 LOGISTIC: y = 1 / (1 + e^−x); 3 activation alone: y = act(x).
// n and c count vec4 with VEC4.
#extension GL_GOOGLE_include_directive : require
#include "detector.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const int OP = 0;
layout(constant_id = 2) const int ACT = 0;
#ifdef VEC4
#define VT vec4
#else
#define VT float
#endif
layout(std430, binding = 0) readonly buffer AB { VT A[]; };
layout(std430, binding = 1) readonly buffer BB { VT B[]; };
layout(std430, binding = 2) writeonly buffer YB { VT Y[]; };
layout(push_constant) uniform P { uint n, c; } p;

void main() {
  uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (i >= p.n) return;
  VT x = A[i];
  if (OP == 0) Y[i] = haptic_prelu(x, B[i % p.c]);
  else if (OP == 1) Y[i] = haptic_act(x + B[i], ACT);
  else if (OP == 2) Y[i] = VT(1.0) / (VT(1.0) + exp(-x));
  else Y[i] = haptic_act(x, ACT);
}
