#version 450
// TFLite RESIZE_BILINEAR (reference_ops::ResizeBilinear): for output row y the source row is
// s = (y + 0.5)·scale − 0.5 with half-pixel centres, else y·scale, where scale = in / out, or
// (in − 1) / (out − 1) with align_corners; y0 = max(floor(s), 0), y1 = min(ceil(s), in − 1),
// weights 1 − (s − y0) and s − y0; the same along x. One invocation per output pixel and
// channel group (VEC4: 4 channels).
layout(local_size_x_id = 0) in;
#ifdef VEC4
#define VT vec4
#else
#define VT float
#endif
layout(std430, binding = 0) readonly buffer XB { VT X[]; };
layout(std430, binding = 1) writeonly buffer YB { VT Y[]; };
layout(push_constant) uniform P {
  uint N, H, W, CV, OH, OW;
  float scale_h, scale_w;
  uint half_pixel;
} p;

void source(uint o, float scale, uint size, out uint lo, out uint hi, out float f) {
  float s = p.half_pixel != 0u ? (float(o) + 0.5) * scale - 0.5 : float(o) * scale;
  int l = max(int(floor(s)), 0);
  int h = min(int(ceil(s)), int(size) - 1);
  lo = uint(l);
  hi = uint(h);
  f = s - float(l);
}

void main() {
  uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (i >= p.N * p.OH * p.OW * p.CV) return;
  uint cg = i % p.CV, t = i / p.CV;
  uint ow = t % p.OW; t /= p.OW;
  uint oh = t % p.OH, n = t / p.OH;
  uint y0, y1, x0, x1;
  float fy, fx;
  source(oh, p.scale_h, p.H, y0, y1, fy);
  source(ow, p.scale_w, p.W, x0, x1, fx);
  uint r0 = (n * p.H + y0) * p.W, r1 = (n * p.H + y1) * p.W;
  VT a = X[(r0 + x0) * p.CV + cg], b = X[(r0 + x1) * p.CV + cg];
  VT c = X[(r1 + x0) * p.CV + cg], d = X[(r1 + x1) * p.CV + cg];
  Y[i] = a * ((1.0 - fy) * (1.0 - fx)) + c * (fy * (1.0 - fx)) + b * ((1.0 - fy) * fx) + d * (fy * fx);
}
