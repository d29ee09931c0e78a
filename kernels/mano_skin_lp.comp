#version 450
// MANO, per vertex (SPEC §2 steps 1, 3, 5) for CPU devices (lavapipe): mano_skin.comp's blend
// shapes, pose correctives and skinning, one invocation per (block of TN items, block of TV
// vertices).
// Lavapipe runs the invocations of a workgroup as the lanes of a CPU vector and a load's cost is
// per lane, so the loads set the time: here each vertex's shape and corrective
// directions and skinning weights are loaded once for the TN items of the block, each item's
// pose feature and skinning transforms once for the TV vertices, and the correctives are
// vec4s along the pose feature: posedirs repacked by the host as (V, 3, P4) and the feature
// written by mano_pose.comp with rows of P4 (P4 = 9(J−1) rounded up to 4, both zero-padded).
// Per 4 feature entries an invocation loads 3·TV + TN vec4s for 12·TV·TN FMAs, per joint
// TV + 3·TN loads for as many. Lanes are consecutive vertex blocks of one item block.
layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint TN = 16;  // items per invocation
layout(constant_id = 2) const uint TV = 8;   // vertices per invocation

// Every input is a texel buffer (model/mano_vk.cpp binds them with in_texels; R32F for the
// float arrays, RGBA32F for the vec4 ones): lavapipe gathers texel fetches where it loads
// storage buffers lane by lane (engine/pipeline.h).
layout(binding = 0) uniform samplerBuffer betas_t;       // R32F
layout(binding = 1) uniform samplerBuffer feat_t;        // (N, P4/4) RGBA32F
layout(binding = 2) uniform samplerBuffer A_t;           // (N, J, 3) RGBA32F
layout(binding = 3) uniform samplerBuffer v_template_t;  // (V, 3) R32F
layout(binding = 4) uniform samplerBuffer shapedirs_t;   // (V, 3, nb) R32F
layout(binding = 5) uniform samplerBuffer posedirs_t;    // (V, 3, P4/4) RGBA32F
layout(binding = 6) uniform samplerBuffer weights_t;     // (V, J) R32F
float betas(uint i) { return texelFetch(betas_t, int(i)).x; }
vec4 feat(uint i) { return texelFetch(feat_t, int(i)); }
vec4 A(uint i) { return texelFetch(A_t, int(i)); }
float v_template(uint i) { return texelFetch(v_template_t, int(i)).x; }
float shapedirs(uint i) { return texelFetch(shapedirs_t, int(i)).x; }
vec4 posedirs(uint i) { return texelFetch(posedirs_t, int(i)); }
float weights(uint i) { return texelFetch(weights_t, int(i)).x; }
layout(std430, binding = 7) writeonly buffer OB { float verts[]; };       // (N, V, 3)
layout(push_constant) uniform P { uint N, V, J, nb, b_off, ldb, P4; } p;

void main() {
  uint id = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  const uint vblocks = (p.V + TV - 1) / TV, blocks = (p.N + TN - 1) / TN;
  if (id >= blocks * vblocks) return;
  const uint v0 = (id % vblocks) * TV, n0 = (id / vblocks) * TN;
  const uint q4 = p.P4 >> 2;
  // Items and vertices past the end repeat the last one and are not written.
  uint item[TN], vert[TV];
  for (uint i = 0; i < TN; ++i) item[i] = min(n0 + i, p.N - 1);
  for (uint u = 0; u < TV; ++u) vert[u] = min(v0 + u, p.V - 1);

  vec3 vp[TV][TN];
  for (uint u = 0; u < TV; ++u) {
    const uint v = vert[u];
    const vec3 base = vec3(v_template(v * 3), v_template(v * 3 + 1), v_template(v * 3 + 2));
    for (uint i = 0; i < TN; ++i) vp[u][i] = base;
  }
  for (uint b = 0; b < p.nb; ++b) {
    float beta[TN];
    for (uint i = 0; i < TN; ++i) beta[i] = betas(p.b_off + item[i] * p.ldb + b);
    for (uint u = 0; u < TV; ++u) {
      const uint sd = vert[u] * 3 * p.nb + b;
      const vec3 dir = vec3(shapedirs(sd), shapedirs(sd + p.nb), shapedirs(sd + 2 * p.nb));
      for (uint i = 0; i < TN; ++i) vp[u][i] = fma(vec3(beta[i]), dir, vp[u][i]);
    }
  }
  for (uint k = 0; k < q4; ++k) {
    vec4 f[TN];
    for (uint i = 0; i < TN; ++i) f[i] = feat(item[i] * q4 + k);
    for (uint u = 0; u < TV; ++u) {
      const uint pd = vert[u] * 3 * q4 + k;
      const vec4 p0 = posedirs(pd), p1 = posedirs(pd + q4), p2 = posedirs(pd + 2 * q4);
      for (uint i = 0; i < TN; ++i) vp[u][i] += vec3(dot(f[i], p0), dot(f[i], p1), dot(f[i], p2));
    }
  }
  vec4 t0[TV][TN], t1[TV][TN], t2[TV][TN];
  for (uint u = 0; u < TV; ++u)
    for (uint i = 0; i < TN; ++i) {
      t0[u][i] = vec4(0.0);
      t1[u][i] = vec4(0.0);
      t2[u][i] = vec4(0.0);
    }
  for (uint j = 0; j < p.J; ++j) {
    float w[TV];
    bool any = false;
    for (uint u = 0; u < TV; ++u) {
      w[u] = weights(vert[u] * p.J + j);
      any = any || w[u] != 0.0;
    }
    if (!any) continue;
    for (uint i = 0; i < TN; ++i) {
      const uint a = (item[i] * p.J + j) * 3;
      const vec4 a0 = A(a), a1 = A(a + 1), a2 = A(a + 2);
      for (uint u = 0; u < TV; ++u) {
        t0[u][i] = fma(vec4(w[u]), a0, t0[u][i]);
        t1[u][i] = fma(vec4(w[u]), a1, t1[u][i]);
        t2[u][i] = fma(vec4(w[u]), a2, t2[u][i]);
      }
    }
  }
  for (uint u = 0; u < TV; ++u) {
    if (v0 + u >= p.V) break;
    for (uint i = 0; i < TN; ++i) {
      if (n0 + i >= p.N) break;
      const vec4 h = vec4(vp[u][i], 1.0);
      const uint o = (item[i] * p.V + vert[u]) * 3;
      verts[o] = dot(t0[u][i], h);
      verts[o + 1] = dot(t1[u][i], h);
      verts[o + 2] = dot(t2[u][i], h);
    }
  }
}
