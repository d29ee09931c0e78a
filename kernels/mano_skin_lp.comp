#version 450
// MANO, per vertex (SPEC §2 steps 1, 3, 5) for CPU devices (lavapipe): mano_skin.comp's blend
// shapes, pose correctives and skinning, one invocation per (block of TN items, vertex).
// Lavapipe runs the invocations of a workgroup as the lanes of a CPU vector and loads storage
// buffers lane by lane, so the loads set the time: here each vertex's shape and corrective
// directions and skinning weights are loaded once for the TN items of the block, and the
// correctives are vec4s along the pose feature: posedirs repacked by the host as (V, 3, P4)
// and the feature written by mano_pose.comp with rows of P4 (P4 = 9(J−1) rounded up to 4,
// both zero-padded), so per 4 feature entries an invocation loads 3 + TN vec4s for 12·TN FMAs.
// Lanes are consecutive vertices of one block, whose skinning transforms are the same rows.
layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint TN = 8;

layout(std430, binding = 0) readonly buffer BB { float betas[]; };
layout(std430, binding = 1) readonly buffer FB { vec4 feat[]; };          // (N, P4/4)
layout(std430, binding = 2) readonly buffer AB { vec4 A[]; };             // (N, J, 3)
layout(std430, binding = 3) readonly buffer VT { float v_template[]; };   // (V, 3)
layout(std430, binding = 4) readonly buffer SD { float shapedirs[]; };    // (V, 3, nb)
layout(std430, binding = 5) readonly buffer PD { vec4 posedirs[]; };      // (V, 3, P4/4)
layout(std430, binding = 6) readonly buffer WB { float weights[]; };      // (V, J)
layout(std430, binding = 7) writeonly buffer OB { float verts[]; };       // (N, V, 3)
layout(push_constant) uniform P { uint N, V, J, nb, b_off, ldb, P4; } p;

void main() {
  uint id = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  const uint blocks = (p.N + TN - 1) / TN;
  if (id >= blocks * p.V) return;
  const uint v = id % p.V, n0 = (id / p.V) * TN;
  const uint q4 = p.P4 >> 2;
  uint item[TN];  // items past the end repeat the last one and are not written
  for (uint i = 0; i < TN; ++i) item[i] = min(n0 + i, p.N - 1);

  vec3 vp[TN];
  const vec3 base = vec3(v_template[v * 3], v_template[v * 3 + 1], v_template[v * 3 + 2]);
  for (uint i = 0; i < TN; ++i) vp[i] = base;
  for (uint b = 0; b < p.nb; ++b) {
    const uint sd = v * 3 * p.nb + b;
    const vec3 dir = vec3(shapedirs[sd], shapedirs[sd + p.nb], shapedirs[sd + 2 * p.nb]);
    for (uint i = 0; i < TN; ++i) vp[i] = fma(vec3(betas[p.b_off + item[i] * p.ldb + b]), dir, vp[i]);
  }
  const uint pd = v * 3 * q4;
  for (uint k = 0; k < q4; ++k) {
    const vec4 p0 = posedirs[pd + k], p1 = posedirs[pd + q4 + k], p2 = posedirs[pd + 2 * q4 + k];
    for (uint i = 0; i < TN; ++i) {
      const vec4 f = feat[item[i] * q4 + k];
      vp[i] += vec3(dot(f, p0), dot(f, p1), dot(f, p2));
    }
  }
  vec4 t0[TN], t1[TN], t2[TN];
  for (uint i = 0; i < TN; ++i) {
    t0[i] = vec4(0.0);
    t1[i] = vec4(0.0);
    t2[i] = vec4(0.0);
  }
  for (uint j = 0; j < p.J; ++j) {
    const float w = weights[v * p.J + j];
    if (w == 0.0) continue;
    for (uint i = 0; i < TN; ++i) {
      const uint a = (item[i] * p.J + j) * 3;
      t0[i] = fma(vec4(w), A[a], t0[i]);
      t1[i] = fma(vec4(w), A[a + 1], t1[i]);
      t2[i] = fma(vec4(w), A[a + 2], t2[i]);
    }
  }
  for (uint i = 0; i < TN; ++i) {
    if (n0 + i >= p.N) break;
    const vec4 h = vec4(vp[i], 1.0);
    const uint o = (item[i] * p.V + v) * 3;
    verts[o] = dot(t0[i], h);
    verts[o + 1] = dot(t1[i], h);
    verts[o + 2] = dot(t2[i], h);
  }
}
