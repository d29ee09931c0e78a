#version 450
// 6D -> rotation (Zhou et al.): the six numbers are the first two columns of R; Gram-Schmidt
// gives b1, b2 and b3 = b1 × b2. Row-major output, columns b1, b2, b3.
layout(local_size_x_id = 0) in;
layout(std430, binding = 0) readonly buffer AB { float a[]; };
layout(std430, binding = 1) writeonly buffer RB { float R[]; };
layout(push_constant) uniform P { uint n, a_off, lda, per_row; } p;

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= p.n) return;
  // Set i is joint (i % per_row) of row (i / per_row); rows may be wider than per_row*6.
  uint base = p.a_off + (i / p.per_row) * p.lda + (i % p.per_row) * 6;
  vec3 u = vec3(a[base], a[base + 1], a[base + 2]);
  vec3 v = vec3(a[base + 3], a[base + 4], a[base + 5]);
  vec3 b1 = u / max(length(u), 1e-12);
  vec3 w = v - dot(b1, v) * b1;
  vec3 b2 = w / max(length(w), 1e-12);
  vec3 b3 = cross(b1, b2);
  uint o = i * 9;
  R[o + 0] = b1.x; R[o + 1] = b2.x; R[o + 2] = b3.x;
  R[o + 3] = b1.y; R[o + 4] = b2.y; R[o + 5] = b3.y;
  R[o + 6] = b1.z; R[o + 7] = b2.z; R[o + 8] = b3.z;
}
