#version 450
// LayerNorm over the last axis (biased variance, affine) for CPU devices (lavapipe): a
// workgroup of one subgroup normalises RPW rows, no shared memory and no barriers. Lavapipe runs
// the invocations of a workgroup as the lanes of one CPU vector and loads storage buffers lane
// by lane, so kernels/layernorm.comp's workgroup-wide tree reductions (a barrier per step, a
// coroutine switch each there) and its three reads of every element cost far more than the
// arithmetic. Here lane t owns the vec4 columns t, t + lx, ... (NV of them): it loads its gamma
// and beta once for all RPW rows, and each row once into registers; subgroupAdd (a horizontal
// add of one vector there) gives the sums. Two passes over the registers (mean, then the
// centred sum of squares), as layernorm.comp, so large offsets do not cancel. Needs the
// workgroup within one subgroup, cols ≤ 4·lx·NV, and cols, the offsets and the leading
// dimensions multiples of 4 (model/ops/layernorm.cpp checks).
#extension GL_KHR_shader_subgroup_arithmetic : require
layout(local_size_x_id = 0) in;
// Room for vec4 columns per lane (cols ≤ 2048 at 8 lanes). One size for every row length: the
// loops run to the row's own count and are not unrolled, and lavapipe compiles this in 0.3 s
// of CPU time, where NV = 32 took 10 s and NV = 256 3 s (measured, shader cache off).
layout(constant_id = 1) const uint NV = 64;
layout(constant_id = 2) const uint RPW = 16;  // rows per workgroup
// X, gamma and beta are texel buffers (model/ops/layernorm.cpp binds them with in_texels):
// lavapipe gathers texel fetches where it loads storage buffers lane by lane (engine/pipeline.h).
layout(binding = 0) uniform samplerBuffer X;
layout(binding = 1) uniform samplerBuffer gamma;
layout(binding = 2) uniform samplerBuffer beta;
layout(std430, binding = 3) writeonly buffer YB { vec4 Y[]; };
layout(push_constant) uniform P { uint rows, cols; float eps; uint x_off, y_off, ldx, ldy; } p;

void main() {
  const uint t = gl_LocalInvocationID.x, lx = gl_WorkGroupSize.x;
  const uint r0 = (gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x) * RPW;
  if (r0 >= p.rows) return;  // uniform across the workgroup
  const uint c4 = p.cols >> 2, nv = (c4 + lx - 1) / lx;
  vec4 g[NV], b[NV];
  for (uint k = 0; k < nv; ++k) {
    uint q = t + k * lx;
    g[k] = q < c4 ? texelFetch(gamma, int(q)) : vec4(0.0);
    b[k] = q < c4 ? texelFetch(beta, int(q)) : vec4(0.0);
  }
  const uint r1 = min(r0 + RPW, p.rows);
  for (uint r = r0; r < r1; ++r) {
    const uint xb = (p.x_off + r * p.ldx) >> 2, yb = (p.y_off + r * p.ldy) >> 2;
    vec4 x[NV];
    vec4 s = vec4(0.0);
    for (uint k = 0; k < nv; ++k) {
      uint q = t + k * lx;
      x[k] = q < c4 ? texelFetch(X, int(xb + q)) : vec4(0.0);
      s += x[k];
    }
    const float mean = subgroupAdd((s.x + s.y) + (s.z + s.w)) / float(p.cols);
    vec4 ss = vec4(0.0);
    for (uint k = 0; k < nv; ++k) {
      vec4 d = t + k * lx < c4 ? x[k] - mean : vec4(0.0);
      ss = fma(d, d, ss);
    }
    const float var = subgroupAdd((ss.x + ss.y) + (ss.z + ss.w)) / float(p.cols);
    const float inv = inversesqrt(var + p.eps);
    for (uint k = 0; k < nv; ++k) {
      uint q = t + k * lx;
      if (q < c4) Y[yb + q] = (x[k] - mean) * inv * g[k] + b[k];
    }
  }
}
