#version 450
// O = softmax(Q·Kᵀ·scale)·V for CPU devices (lavapipe): one invocation per (sequence, head,
// block of TQ query rows), the block's queries and outputs held in registers as vec4s, no shared
// memory and no barriers (both cost there), keys in chunks of CH for one softmax rescale per
// chunk. Lavapipe runs the invocations of a workgroup as the lanes of a CPU vector and loads
// storage buffers lane by lane, whatever the addresses, so the loads, not the FMAs, set the
// time: a vec4 load moves four values for the price of about one, and each key and value vec4
// loaded serves the TQ queries of the block (TQ = 1 where a head has a single query). The lanes
// of a workgroup are consecutive query blocks of one head, so their loads hit the same lines.
// Needs dh, every offset and every leading dimension to be multiples of 4 (model/ops/attention.cpp
// falls back to attention.comp otherwise).
layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint DH4 = 16;  // head dimension / 4
layout(constant_id = 2) const uint TQ = 1;    // query rows per invocation
const uint CH = 8;

// Q, K and V are texel buffers (model/ops/attention.cpp binds them with in_texels): lavapipe
// gathers texel fetches where it loads storage buffers lane by lane (engine/pipeline.h).
layout(binding = 0) uniform samplerBuffer Q;
layout(binding = 1) uniform samplerBuffer K;
layout(binding = 2) uniform samplerBuffer V;
layout(std430, binding = 3) writeonly buffer OB { vec4 O[]; };
layout(push_constant) uniform P {
  uint batch, heads, Lq, Lk, dh;
  uint q_off, k_off, v_off, o_off;  // element offsets of the first row's head 0
  uint ldq, ldk, ldv, ldo;
  float scale;
} p;

void main() {
  const uint blocks = (p.Lq + TQ - 1) / TQ;
  uint id = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (id >= p.batch * p.heads * blocks) return;
  const uint i0 = (id % blocks) * TQ;
  const uint h = (id / blocks) % p.heads;
  const uint s = id / (blocks * p.heads);
  const uint kb = (p.k_off + s * p.Lk * p.ldk + h * p.dh) / 4, ldk4 = p.ldk / 4;
  const uint vb = (p.v_off + s * p.Lk * p.ldv + h * p.dh) / 4, ldv4 = p.ldv / 4;

  vec4 q[TQ][DH4];
  vec4 acc[TQ][DH4];
  float mx[TQ], sum[TQ];
  for (uint i = 0; i < TQ; ++i) {
    // Rows past the end repeat the last one and are not written.
    const uint qb = (p.q_off + (s * p.Lq + min(i0 + i, p.Lq - 1)) * p.ldq + h * p.dh) / 4;
    for (uint d = 0; d < DH4; ++d) {
      q[i][d] = texelFetch(Q, int(qb + d)) * p.scale;
      acc[i][d] = vec4(0.0);
    }
    mx[i] = -3.402823466e38;
    sum[i] = 0.0;
  }
  for (uint j0 = 0; j0 < p.Lk; j0 += CH) {
    const uint n = min(CH, p.Lk - j0);
    float l[TQ][CH];
    float cm[TQ];
    for (uint i = 0; i < TQ; ++i) cm[i] = mx[i];
    for (uint jj = 0; jj < n; ++jj) {
      const uint kr = kb + (j0 + jj) * ldk4;
      vec4 a[TQ];
      for (uint i = 0; i < TQ; ++i) a[i] = vec4(0.0);
      for (uint d = 0; d < DH4; ++d) {
        const vec4 k = texelFetch(K, int(kr + d));
        for (uint i = 0; i < TQ; ++i) a[i] = fma(q[i][d], k, a[i]);
      }
      for (uint i = 0; i < TQ; ++i) {
        l[i][jj] = (a[i].x + a[i].y) + (a[i].z + a[i].w);
        cm[i] = max(cm[i], l[i][jj]);
      }
    }
    for (uint i = 0; i < TQ; ++i) {
      const float corr = exp(mx[i] - cm[i]);
      sum[i] *= corr;
      for (uint d = 0; d < DH4; ++d) acc[i][d] *= corr;
      mx[i] = cm[i];
    }
    for (uint jj = 0; jj < n; ++jj) {
      const uint vr = vb + (j0 + jj) * ldv4;
      float w[TQ];
      for (uint i = 0; i < TQ; ++i) {
        w[i] = exp(l[i][jj] - cm[i]);
        sum[i] += w[i];
      }
      for (uint d = 0; d < DH4; ++d) {
        const vec4 v = texelFetch(V, int(vr + d));
        for (uint i = 0; i < TQ; ++i) acc[i][d] = fma(vec4(w[i]), v, acc[i][d]);
      }
    }
  }
  for (uint i = 0; i < TQ; ++i) {
    if (i0 + i >= p.Lq) break;
    const uint ob = (p.o_off + (s * p.Lq + i0 + i) * p.ldo + h * p.dh) / 4;
    const float inv = sum[i] > 0.0 ? 1.0 / sum[i] : 0.0;  // no keys: zeros, as the CPU path gives
    for (uint d = 0; d < DH4; ++d) O[ob + d] = acc[i][d] * inv;
  }
}
