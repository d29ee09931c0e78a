#version 450
// O = softmax(Q·Kᵀ·scale)·V, one workgroup per (sequence, head, query row). Keys arrive in
// chunks of WG: each lane scores one key, the chunk's weights go through shared memory, then
// each lane accumulates its own output columns (d = lane, lane + WG, ...). A running maximum
// and sum (online softmax) rescale what is accumulated, so any key count works in one pass
// without overflow, and no per-invocation arrays of head size are needed.
layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint WG = 64;   // must equal local_size_x
const uint DH_MAX = 256;
const uint PER_LANE = 4;                      // DH_MAX / 64 columns at WG = 64

layout(std430, binding = 0) readonly buffer QB { float Q[]; };
layout(std430, binding = 1) readonly buffer KB { float K[]; };
layout(std430, binding = 2) readonly buffer VB { float V[]; };
layout(std430, binding = 3) writeonly buffer OB { float O[]; };
layout(push_constant) uniform P {
  uint batch, heads, Lq, Lk, dh;
  uint q_off, k_off, v_off, o_off;  // element offsets of the first row's head 0
  uint ldq, ldk, ldv, ldo;
  float scale;
} p;

shared float q_s[DH_MAX];
shared float w_s[WG];
shared float red[WG];

float reduce_max(float v) {
  uint t = gl_LocalInvocationID.x;
  red[t] = v;
  barrier();
  for (uint s = WG / 2; s > 0; s >>= 1) {
    if (t < s) red[t] = max(red[t], red[t + s]);
    barrier();
  }
  float r = red[0];
  barrier();
  return r;
}

float reduce_sum(float v) {
  uint t = gl_LocalInvocationID.x;
  red[t] = v;
  barrier();
  for (uint s = WG / 2; s > 0; s >>= 1) {
    if (t < s) red[t] += red[t + s];
    barrier();
  }
  float r = red[0];
  barrier();
  return r;
}

void main() {
  uint row = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
  if (row >= p.batch * p.heads * p.Lq) return;  // uniform across the workgroup
  uint t = gl_LocalInvocationID.x;
  uint i = row % p.Lq;
  uint h = (row / p.Lq) % p.heads;
  uint s = row / (p.Lq * p.heads);
  uint qb = p.q_off + (s * p.Lq + i) * p.ldq + h * p.dh;
  for (uint d = t; d < p.dh; d += WG) q_s[d] = Q[qb + d] * p.scale;
  barrier();

  float acc[PER_LANE];
  for (uint c = 0; c < PER_LANE; ++c) acc[c] = 0.0;
  float mx = -3.402823466e38;
  float sum = 0.0;
  for (uint j0 = 0; j0 < p.Lk; j0 += WG) {
    uint j = j0 + t;
    float logit = -3.402823466e38;
    if (j < p.Lk) {
      uint kb = p.k_off + (s * p.Lk + j) * p.ldk + h * p.dh;
      logit = 0.0;
      for (uint d = 0; d < p.dh; ++d) logit = fma(q_s[d], K[kb + d], logit);
    }
    float nm = max(mx, reduce_max(logit));
    float w = j < p.Lk ? exp(logit - nm) : 0.0;
    float corr = exp(mx - nm);
    sum = sum * corr + reduce_sum(w);
    w_s[t] = w;
    barrier();
    uint n = min(WG, p.Lk - j0);
    for (uint c = 0; c < PER_LANE; ++c) {
      uint d = t + c * WG;
      if (d >= p.dh) break;
      float a = acc[c] * corr;
      uint vb = p.v_off + (s * p.Lk + j0) * p.ldv + h * p.dh + d;
      for (uint jj = 0; jj < n; ++jj) a = fma(w_s[jj], V[vb + jj * p.ldv], a);
      acc[c] = a;
    }
    barrier();
    mx = nm;
  }
  uint ob = p.o_off + (s * p.Lq + i) * p.ldo + h * p.dh;
  float inv = 1.0 / sum;
  for (uint c = 0; c < PER_LANE; ++c) {
    uint d = t + c * WG;
    if (d < p.dh) O[ob + d] = acc[c] * inv;
  }
}
