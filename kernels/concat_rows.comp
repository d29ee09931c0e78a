#version 450
// One input of a CONCATENATION: x (outer, inner) into columns [off, off + inner) of
// y (outer, ldy). VEC4: inner, ldy and off multiples of 4 (push constants count vec4).
layout(local_size_x_id = 0) in;
#ifdef VEC4
#define VT vec4
#else
#define VT float
#endif
layout(std430, binding = 0) readonly buffer XB { VT X[]; };
layout(std430, binding = 1) writeonly buffer YB { VT Y[]; };
layout(push_constant) uniform P { uint outer, inner, ldy, off; } p;

void main() {
  uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (i >= p.outer * p.inner) return;
  uint o = i / p.inner, j = i % p.inner;
  Y[o * p.ldy + p.off + j] = X[i];
}
