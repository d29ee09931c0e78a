#version 450
// Patch embedding, first half: gathers every patch of the column-sliced, zero-padded image into
// one row of (N·gh·gw, 3·p·p), in the conv weight's (c, ky, kx) order, so the convolution is a
// single matmul against the (C, 3·p·p) weight.
layout(local_size_x_id = 0) in;
layout(std430, binding = 0) readonly buffer IB { float img[]; };
layout(std430, binding = 1) writeonly buffer OB { float cols[]; };
layout(push_constant) uniform P { uint N, H, Wfull, col0, Wc, pad, ps, gh, gw; } p;

void main() {
  uint kk = 3 * p.ps * p.ps;
  uint idx = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  uint total = p.N * p.gh * p.gw * kk;
  if (idx >= total) return;
  uint e = idx % kk;
  uint tok = (idx / kk) % (p.gh * p.gw);
  uint n = idx / (kk * p.gh * p.gw);
  uint c = e / (p.ps * p.ps);
  uint ky = (e / p.ps) % p.ps;
  uint kx = e % p.ps;
  int y = int((tok / p.gw) * p.ps + ky) - int(p.pad);
  int x = int((tok % p.gw) * p.ps + kx) - int(p.pad);
  float v = 0.0;
  if (y >= 0 && y < int(p.H) && x >= 0 && x < int(p.Wc))
    v = img[((n * 3 + c) * p.H + uint(y)) * p.Wfull + p.col0 + uint(x)];
  cols[idx] = v;
}
