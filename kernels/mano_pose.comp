#version 450
// MANO, per item (SPEC §2 steps 2-4): rest joints from the folded regressor
// (J_regressor·v_template and J_regressor·shapedirs), the pose feature R[j] − I, and forward
// kinematics along the parent table. One invocation per item: J is small and the chain is
// serial. Writes the skinning transforms A (3×4 per joint, rest joint removed), the posed
// joints and the pose feature for mano_skin.comp.
layout(local_size_x_id = 0) in;
const int J_MAX = 64;

layout(std430, binding = 0) readonly buffer RB { float R[]; };         // (N, J, 3, 3)
layout(std430, binding = 1) readonly buffer BB { float betas[]; };     // row n at b_off + n*ldb
layout(std430, binding = 2) readonly buffer JT { float j_template[]; };   // (J, 3)
layout(std430, binding = 3) readonly buffer JS { float j_shapedirs[]; };  // (J, 3, nb)
layout(std430, binding = 4) readonly buffer PB { int parents[]; };        // (J)
layout(std430, binding = 5) writeonly buffer AB { float A[]; };       // (N, J, 12)
layout(std430, binding = 6) writeonly buffer JB { float joints[]; };  // (N, J, 3)
layout(std430, binding = 7) writeonly buffer FB { float feat[]; };    // row n at n·ldf, 9(J-1) used
// ldf ≥ 9(J−1): the feature's row stride; the entries past 9(J−1) are written as zeros (the
// rows of 4 of mano_skin_lp.comp).
layout(push_constant) uniform P { uint N, J, nb, r_off, b_off, ldb, ldf; } p;

void main() {
  uint n = gl_GlobalInvocationID.x;
  if (n >= p.N) return;
  vec3 jr[J_MAX];
  mat3 gr[J_MAX];
  vec3 gt[J_MAX];
  uint rb = p.r_off + n * p.J * 9;
  uint bb = p.b_off + n * p.ldb;
  for (uint j = 0; j < p.J; ++j) {
    vec3 s = vec3(j_template[j * 3], j_template[j * 3 + 1], j_template[j * 3 + 2]);
    for (uint b = 0; b < p.nb; ++b) {
      float beta = betas[bb + b];
      s += beta * vec3(j_shapedirs[(j * 3) * p.nb + b], j_shapedirs[(j * 3 + 1) * p.nb + b],
                       j_shapedirs[(j * 3 + 2) * p.nb + b]);
    }
    jr[j] = s;
  }
  uint P9 = 9 * (p.J - 1);
  for (uint j = 1; j < p.J; ++j)
    for (uint e = 0; e < 9; ++e)
      feat[n * p.ldf + (j - 1) * 9 + e] = R[rb + j * 9 + e] - ((e % 4 == 0) ? 1.0 : 0.0);
  for (uint k = P9; k < p.ldf; ++k) feat[n * p.ldf + k] = 0.0;
  for (uint j = 0; j < p.J; ++j) {
    // GLSL matrices are column-major: column c holds R[.][c].
    uint o = rb + j * 9;
    mat3 L = mat3(R[o + 0], R[o + 3], R[o + 6], R[o + 1], R[o + 4], R[o + 7], R[o + 2], R[o + 5], R[o + 8]);
    int par = parents[j];
    vec3 t = par < 0 ? jr[j] : jr[j] - jr[par];
    if (par < 0) {
      gr[j] = L;
      gt[j] = t;
    } else {
      gr[j] = gr[par] * L;
      gt[j] = gr[par] * t + gt[par];
    }
    vec3 ta = gt[j] - gr[j] * jr[j];
    uint a = (n * p.J + j) * 12;
    for (int r = 0; r < 3; ++r) {
      A[a + r * 4 + 0] = gr[j][0][r];
      A[a + r * 4 + 1] = gr[j][1][r];
      A[a + r * 4 + 2] = gr[j][2][r];
      A[a + r * 4 + 3] = ta[r];
      joints[(n * p.J + j) * 3 + r] = gt[j][r];
    }
  }
}
