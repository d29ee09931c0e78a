#version 450
// TFLite MEAN over axes [1, 2] of NHWC: y (N, C) = Σ_hw x / (H·W), summed in float32 in pixel
// order. One invocation per image and channel group (VEC4: 4 channels).
layout(local_size_x_id = 0) in;
#ifdef VEC4
#define VT vec4
#else
#define VT float
#endif
layout(std430, binding = 0) readonly buffer XB { VT X[]; };
layout(std430, binding = 1) writeonly buffer YB { VT Y[]; };
layout(push_constant) uniform P { uint N, HW, CV; } p;

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= p.N * p.CV) return;
  uint cg = i % p.CV, n = i / p.CV;
  VT s = VT(0.0);
  for (uint q = 0; q < p.HW; ++q) s += X[(n * p.HW + q) * p.CV + cg];
  Y[i] = s / float(p.HW);
}
