#version 450
// Elementwise ops on float buffers: OP 0: x += y; 1: X (rows, cols) += v (cols) on every row;
// 2: x *= alpha; 3: y = x + v broadcast by row, written elsewhere (y = X + v).
layout(local_size_x_id = 0) in;
layout(constant_id = 1) const int OP = 0;
layout(std430, binding = 0) buffer XB { float X[]; };
layout(std430, binding = 1) readonly buffer YB { float Yin[]; };
layout(std430, binding = 2) writeonly buffer OB { float Out[]; };
layout(push_constant) uniform P { uint n, cols; float alpha; uint x_off, y_off, o_off; } p;

void main() {
  uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (i >= p.n) return;
  if (OP == 0) X[p.x_off + i] += Yin[p.y_off + i];
  else if (OP == 1) X[p.x_off + i] += Yin[p.y_off + i % p.cols];
  else if (OP == 2) X[p.x_off + i] *= p.alpha;
  else if (OP == 3) Out[p.o_off + i] = X[p.x_off + i] + Yin[p.y_off + i % p.cols];
}
