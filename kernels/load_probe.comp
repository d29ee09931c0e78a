#version 450
// The cost of a load at per-lane addresses (bench/lib/kernel_bench.cpp, load_probe_vk): each
// invocation sums ITERS vec4s from a 64 KiB table, 64 vec4s apart from its neighbour's. TEXEL
// reads through a uniform texel buffer, else a storage buffer. On lavapipe (Mesa 22.3) the
// two differ ~10x, which is why its kernels read texels (engine/pipeline.h).
layout(local_size_x = 64) in;
#ifdef TEXEL
layout(binding = 0) uniform samplerBuffer A;
vec4 at(uint i) { return texelFetch(A, int(i)); }
#else
layout(std430, binding = 0) readonly buffer AB { vec4 A[]; };
vec4 at(uint i) { return A[i]; }
#endif
layout(std430, binding = 1) writeonly buffer OB { float o[]; };
layout(push_constant) uniform P { uint n, iters; } p;

void main() {
  const uint g = gl_GlobalInvocationID.x;
  vec4 s = vec4(0.0);
  uint idx = (g * 97u) % p.n;
  for (uint i = 0; i < p.iters; ++i) {
    s += at(idx);
    idx += 64u;
    if (idx >= p.n) idx -= p.n;
  }
  o[g] = (s.x + s.y) + (s.z + s.w);
}
