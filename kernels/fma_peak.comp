#version 450
// The device's sustained float32 FMA rate: eight independent vec4 FMA chains per invocation, so
// the compiler can neither fold them nor stall on one. The bench divides kernel GFLOP/s by this.
layout(local_size_x_id = 0) in;
layout(std430, binding = 0) writeonly buffer OB { float outv[]; };
layout(push_constant) uniform P { uint iters; float seed; } p;

void main() {
  vec4 a0 = vec4(gl_GlobalInvocationID.x) * 1e-9 + p.seed, a1 = a0 + 0.1, a2 = a0 + 0.2,
       a3 = a0 + 0.3, a4 = a0 + 0.4, a5 = a0 + 0.5, a6 = a0 + 0.6, a7 = a0 + 0.7;
  const vec4 m = vec4(0.9999), c = vec4(1e-4);
  for (uint i = 0; i < p.iters; ++i) {
    a0 = fma(a0, m, c); a1 = fma(a1, m, c); a2 = fma(a2, m, c); a3 = fma(a3, m, c);
    a4 = fma(a4, m, c); a5 = fma(a5, m, c); a6 = fma(a6, m, c); a7 = fma(a7, m, c);
  }
  vec4 s = a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7;
  outv[gl_GlobalInvocationID.x] = s.x + s.y + s.z + s.w;
}
