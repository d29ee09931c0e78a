#version 450
// The device's sustained float32 FMA rate, the bound the bench divides kernel GFLOP/s by.
// CHAINS independent vec4 FMA chains per invocation (1..8, chosen at pipeline creation; the
// guards below fold away), because the right number differs per device: a GPU hides the FMA
// latency with other warps and wants few registers per invocation, while lavapipe runs 8
// invocations as one AVX2 vector and each vec4 as 4 such vectors, so the chains are its only
// parallelism inside a core: 2 vec4 = 8 vectors cover 2 pipes × 4 cycles, and 8 vec4 = 32
// vectors no longer fit its 16 registers. The bench measures several and keeps the fastest.
layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint CHAINS = 8;
layout(std430, binding = 0) writeonly buffer OB { float outv[]; };
layout(push_constant) uniform P { uint iters; float seed; } p;

void main() {
  vec4 a0 = vec4(gl_GlobalInvocationID.x) * 1e-9 + p.seed, a1 = a0 + 0.1, a2 = a0 + 0.2,
       a3 = a0 + 0.3, a4 = a0 + 0.4, a5 = a0 + 0.5, a6 = a0 + 0.6, a7 = a0 + 0.7;
  const vec4 m = vec4(0.9999), c = vec4(1e-4);  // converges to 1: no overflow, no denormals
  // Four rounds per trip: the loop's own compare and branch (per lane on lavapipe) stay small
  // beside the FMAs.
  for (uint i = 0; i < p.iters; ++i) {
    for (int u = 0; u < 4; ++u) {
      a0 = fma(a0, m, c);
      if (CHAINS > 1) a1 = fma(a1, m, c);
      if (CHAINS > 2) a2 = fma(a2, m, c);
      if (CHAINS > 3) a3 = fma(a3, m, c);
      if (CHAINS > 4) a4 = fma(a4, m, c);
      if (CHAINS > 5) a5 = fma(a5, m, c);
      if (CHAINS > 6) a6 = fma(a6, m, c);
      if (CHAINS > 7) a7 = fma(a7, m, c);
    }
  }
  vec4 s = a0;
  if (CHAINS > 1) s += a1;
  if (CHAINS > 2) s += a2;
  if (CHAINS > 3) s += a3;
  if (CHAINS > 4) s += a4;
  if (CHAINS > 5) s += a5;
  if (CHAINS > 6) s += a6;
  if (CHAINS > 7) s += a7;
  outv[gl_GlobalInvocationID.x] = s.x + s.y + s.z + s.w;
}
