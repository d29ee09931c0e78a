#version 450
// LayerNorm over the last axis (biased variance, affine): one workgroup per row, two passes
// (mean, then the centred sum of squares) so large offsets do not cancel.
layout(local_size_x_id = 0) in;
layout(std430, binding = 0) readonly buffer XB { float X[]; };
layout(std430, binding = 1) readonly buffer GB { float gamma[]; };
layout(std430, binding = 2) readonly buffer BB { float beta[]; };
layout(std430, binding = 3) writeonly buffer YB { float Y[]; };
layout(push_constant) uniform P { uint rows, cols; float eps; uint x_off, y_off, ldx, ldy; } p;

shared float red[1024];

float reduce_sum(float v) {
  uint t = gl_LocalInvocationID.x;
  red[t] = v;
  barrier();
  for (uint s = gl_WorkGroupSize.x / 2; s > 0; s >>= 1) {
    if (t < s) red[t] += red[t + s];
    barrier();
  }
  float r = red[0];
  barrier();
  return r;
}

void main() {
  uint row = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
  if (row >= p.rows) return;  // uniform across the workgroup
  uint t = gl_LocalInvocationID.x, nt = gl_WorkGroupSize.x;
  uint xb = p.x_off + row * p.ldx, yb = p.y_off + row * p.ldy;
  float s = 0.0;
  for (uint c = t; c < p.cols; c += nt) s += X[xb + c];
  float mean = reduce_sum(s) / float(p.cols);
  float q = 0.0;
  for (uint c = t; c < p.cols; c += nt) {
    float d = X[xb + c] - mean;
    q += d * d;
  }
  float var = reduce_sum(q) / float(p.cols);
  float inv = inversesqrt(var + p.eps);
  for (uint c = t; c < p.cols; c += nt) Y[yb + c] = (X[xb + c] - mean) * inv * gamma[c] + beta[c];
}
