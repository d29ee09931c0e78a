#version 450
// O = softmax(Q·Kᵀ·scale)·V for CPU devices (lavapipe): one invocation per (sequence, head,
// query row), the row's query and output held in registers as vec4s, no shared memory and no
// barriers (both cost there), keys in chunks of CH for one softmax rescale per chunk. Lavapipe
// runs the invocations of a workgroup as the lanes of a CPU vector and loads storage buffers
// lane by lane, so a vec4 load moves four values for the price of one; the lanes of a workgroup
// are consecutive query rows of one head, so their key and value loads hit the same lines.
// Needs dh, every offset and every leading dimension to be multiples of 4 (model/ops/attention.cpp
// falls back to attention.comp otherwise).
layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint DH4 = 16;  // head dimension / 4
const uint CH = 8;

layout(std430, binding = 0) readonly buffer QB { vec4 Q[]; };
layout(std430, binding = 1) readonly buffer KB { vec4 K[]; };
layout(std430, binding = 2) readonly buffer VB { vec4 V[]; };
layout(std430, binding = 3) writeonly buffer OB { vec4 O[]; };
layout(push_constant) uniform P {
  uint batch, heads, Lq, Lk, dh;
  uint q_off, k_off, v_off, o_off;  // element offsets of the first row's head 0
  uint ldq, ldk, ldv, ldo;
  float scale;
} p;

void main() {
  uint row = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (row >= p.batch * p.heads * p.Lq) return;
  uint i = row % p.Lq;
  uint h = (row / p.Lq) % p.heads;
  uint s = row / (p.Lq * p.heads);
  uint qb = (p.q_off + (s * p.Lq + i) * p.ldq + h * p.dh) / 4;
  uint kb = (p.k_off + s * p.Lk * p.ldk + h * p.dh) / 4, ldk4 = p.ldk / 4;
  uint vb = (p.v_off + s * p.Lk * p.ldv + h * p.dh) / 4, ldv4 = p.ldv / 4;

  vec4 q[DH4];
  vec4 acc[DH4];
  for (uint d = 0; d < DH4; ++d) {
    q[d] = Q[qb + d] * p.scale;
    acc[d] = vec4(0.0);
  }
  float mx = -3.402823466e38;
  float sum = 0.0;
  for (uint j0 = 0; j0 < p.Lk; j0 += CH) {
    uint n = min(CH, p.Lk - j0);
    float l[CH];
    float cm = mx;
    for (uint jj = 0; jj < CH; ++jj) {
      l[jj] = -3.402823466e38;
      if (jj < n) {
        uint kr = kb + (j0 + jj) * ldk4;
        vec4 a = vec4(0.0);
        for (uint d = 0; d < DH4; ++d) a = fma(q[d], K[kr + d], a);
        l[jj] = (a.x + a.y) + (a.z + a.w);
        cm = max(cm, l[jj]);
      }
    }
    float corr = exp(mx - cm);
    sum *= corr;
    for (uint d = 0; d < DH4; ++d) acc[d] *= corr;
    for (uint jj = 0; jj < CH; ++jj) {
      if (jj < n) {
        float w = exp(l[jj] - cm);
        sum += w;
        uint vr = vb + (j0 + jj) * ldv4;
        for (uint d = 0; d < DH4; ++d) acc[d] = fma(vec4(w), V[vr + d], acc[d]);
      }
    }
    mx = cm;
  }
  uint ob = (p.o_off + (s * p.Lq + i) * p.ldo + h * p.dh) / 4;
  float inv = sum > 0.0 ? 1.0 / sum : 0.0;  // no keys: zeros, as the CPU path gives
  for (uint d = 0; d < DH4; ++d) O[ob + d] = acc[d] * inv;
}
