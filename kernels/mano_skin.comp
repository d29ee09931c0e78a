#version 450
// MANO, per vertex (SPEC §2 steps 1, 3, 5): blend shapes, pose correctives and linear blend
// skinning by the transforms mano_pose.comp wrote. One invocation per (item, vertex).
layout(local_size_x_id = 0) in;

layout(std430, binding = 0) readonly buffer BB { float betas[]; };
layout(std430, binding = 1) readonly buffer FB { float feat[]; };         // (N, P)
layout(std430, binding = 2) readonly buffer AB { float A[]; };            // (N, J, 12)
layout(std430, binding = 3) readonly buffer VT { float v_template[]; };   // (V, 3)
layout(std430, binding = 4) readonly buffer SD { float shapedirs[]; };    // (V, 3, nb)
layout(std430, binding = 5) readonly buffer PD { float posedirs[]; };     // (P, 3V)
layout(std430, binding = 6) readonly buffer WB { float weights[]; };      // (V, J)
layout(std430, binding = 7) writeonly buffer OB { float verts[]; };       // (N, V, 3)
layout(push_constant) uniform P { uint N, V, J, nb, b_off, ldb; } p;

void main() {
  uint idx = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (idx >= p.N * p.V) return;
  uint n = idx / p.V, v = idx % p.V;
  uint P9 = 9 * (p.J - 1);
  uint bb = p.b_off + n * p.ldb;
  vec3 vp;
  for (uint c = 0; c < 3; ++c) {
    float s = v_template[v * 3 + c];
    for (uint b = 0; b < p.nb; ++b) s = fma(shapedirs[(v * 3 + c) * p.nb + b], betas[bb + b], s);
    float q = 0.0;
    uint col = v * 3 + c, stride = p.V * 3;
    for (uint k = 0; k < P9; ++k) q = fma(feat[n * P9 + k], posedirs[k * stride + col], q);
    vp[c] = s + q;
  }
  vec4 t0 = vec4(0), t1 = vec4(0), t2 = vec4(0);
  for (uint j = 0; j < p.J; ++j) {
    float w = weights[v * p.J + j];
    if (w == 0.0) continue;
    uint a = (n * p.J + j) * 12;
    t0 += w * vec4(A[a], A[a + 1], A[a + 2], A[a + 3]);
    t1 += w * vec4(A[a + 4], A[a + 5], A[a + 6], A[a + 7]);
    t2 += w * vec4(A[a + 8], A[a + 9], A[a + 10], A[a + 11]);
  }
  vec4 h = vec4(vp, 1.0);
  uint o = idx * 3;
  verts[o] = dot(t0, h);
  verts[o + 1] = dot(t1, h);
  verts[o + 2] = dot(t2, h);
}
