#version 450
// TFLite PAD with zeros on an NHWC tensor: y at (n, h, w, c) is x at (n − bn, h − bh, w − bw,
// c − bc) where that lies inside x, else 0. VEC4: channels in groups of 4 (x's and y's channel
// counts and bc multiples of 4; push constants count groups).
layout(local_size_x_id = 0) in;
#ifdef VEC4
#define VT vec4
#else
#define VT float
#endif
layout(std430, binding = 0) readonly buffer XB { VT X[]; };
layout(std430, binding = 1) writeonly buffer YB { VT Y[]; };
layout(push_constant) uniform P {
  uint xn, xh, xw, xc;
  uint yn, yh, yw, yc;
  uint bn, bh, bw, bc;
} p;

void main() {
  uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (i >= p.yn * p.yh * p.yw * p.yc) return;
  uint c = i % p.yc, t = i / p.yc;
  uint w = t % p.yw; t /= p.yw;
  uint h = t % p.yh, n = t / p.yh;
  // Unsigned wrap-around makes "before the start" land past the end.
  uint xn = n - p.bn, xh = h - p.bh, xw = w - p.bw, xc = c - p.bc;
  if (xn < p.xn && xh < p.xh && xw < p.xw && xc < p.xc)
    Y[i] = X[((xn * p.xh + xh) * p.xw + xw) * p.xc + xc];
  else
    Y[i] = VT(0.0);
}
