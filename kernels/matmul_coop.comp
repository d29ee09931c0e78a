#version 450
// Y = act(X·Wᵀ + b) + R on the matrix units of GPUs that offer VK_NV_cooperative_matrix, for
// fp16 weights; same bindings and push constants as matmul.comp. A workgroup of 4 subgroups of
// 32 computes a 64×64 tile of Y, each subgroup a 32×32 quarter held as 2×2 fp32 accumulators of
// 16×16. K advances in slabs of 32 staged in shared memory as fp16: X is rounded to fp16 on the
// way in (what fp16 inference on tensor cores does); products accumulate in fp32. Edges of any
// M, N, K are zero-filled in the slabs. The accumulators go through shared memory so the
// epilogue (bias, GELU, residual, edge masking) runs per element like the other kernels.
// The host picks this kernel only where the device lists fp16×fp16+fp32 16×16×16 at subgroup
// scope and a subgroup of 32 (ops::matmul_kernel_for).
#extension GL_GOOGLE_include_directive : require
#extension GL_NV_cooperative_matrix : require
#extension GL_KHR_memory_scope_semantics : require
#extension GL_EXT_shader_explicit_arithmetic_types_float16 : require
#extension GL_KHR_shader_subgroup_basic : require
#include "common.glsl"

layout(local_size_x = 128) in;
layout(constant_id = 4) const bool HAS_BIAS = false;
layout(constant_id = 5) const int ACT = 0;  // 0 none, 1 exact GELU
layout(constant_id = 6) const bool HAS_RES = false;

// Row strides of the slabs and of the Y tile are multiples of 16 bytes, as matrix loads and
// stores want, and padded off a power of two against bank conflicts.
const uint BM = 64, BN = 64, BK = 32, LDS = BK + 8, LDY = BN + 4;

layout(std430, binding = 0) readonly buffer XB { float X[]; };
layout(std430, binding = 1) readonly buffer WB { uint W[]; };  // fp16 pairs
layout(std430, binding = 2) readonly buffer BB { float bias[]; };
layout(std430, binding = 3) readonly buffer RB { float R[]; };
layout(std430, binding = 4) writeonly buffer YB { float Y[]; };

layout(push_constant) uniform P {
  uint M, N, K;
  uint x_off, w_off, y_off, r_off;
  uint ldx, ldy;
} p;

shared float16_t xs[BM * LDS];  // [m][k]
shared float16_t ws[BN * LDS];  // [n][k], i.e. Wᵀ column-major
shared float ys[BM * LDY];

float w_at(uint i) {
  vec2 h = unpackHalf2x16(W[i >> 1]);
  return (i & 1u) == 0u ? h.x : h.y;
}

void main() {
  const uint tid = gl_LocalInvocationID.x;
  const uint bm = gl_WorkGroupID.y * BM, bn = gl_WorkGroupID.x * BN;
  const uint sm = (gl_SubgroupID / 2) * 32, sn = (gl_SubgroupID % 2) * 32;

  fcoopmatNV<32, gl_ScopeSubgroup, 16, 16> acc[2][2];
  for (uint i = 0; i < 2; ++i)
    for (uint j = 0; j < 2; ++j) acc[i][j] = fcoopmatNV<32, gl_ScopeSubgroup, 16, 16>(0.0);

  for (uint k0 = 0; k0 < p.K; k0 += BK) {
    // 128 invocations fill 64×32 of each operand, 16 elements each, k fastest (coalesced).
    for (uint e = 0; e < 16; ++e) {
      uint idx = tid + e * 128;
      uint r = idx / BK, kk = idx % BK;
      uint k = k0 + kk;
      uint m = bm + r, n = bn + r;
      xs[r * LDS + kk] = float16_t((m < p.M && k < p.K) ? X[p.x_off + m * p.ldx + k] : 0.0);
      ws[r * LDS + kk] = float16_t((n < p.N && k < p.K) ? w_at(p.w_off + n * p.K + k) : 0.0);
    }
    barrier();
    for (uint kk = 0; kk < BK; kk += 16) {
      fcoopmatNV<16, gl_ScopeSubgroup, 16, 16> a[2], b[2];
      for (uint i = 0; i < 2; ++i) coopMatLoadNV(a[i], xs, (sm + 16 * i) * LDS + kk, LDS, false);
      for (uint j = 0; j < 2; ++j) coopMatLoadNV(b[j], ws, (sn + 16 * j) * LDS + kk, LDS, true);
      for (uint i = 0; i < 2; ++i)
        for (uint j = 0; j < 2; ++j) acc[i][j] = coopMatMulAddNV(a[i], b[j], acc[i][j]);
    }
    barrier();
  }

  for (uint i = 0; i < 2; ++i)
    for (uint j = 0; j < 2; ++j)
      coopMatStoreNV(acc[i][j], ys, (sm + 16 * i) * LDY + sn + 16 * j, LDY, false);
  barrier();
  // Neighbouring invocations store neighbouring n.
  for (uint e = 0; e < BM * BN / 128; ++e) {
    uint idx = tid + e * 128;
    uint r = idx / BN, c = idx % BN;
    uint m = bm + r, n = bn + c;
    if (m >= p.M || n >= p.N) continue;
    float v = ys[r * LDY + c];
    if (HAS_BIAS) v += bias[n];
    if (ACT == 1) v = haptic_gelu(v);
    if (HAS_RES) v += R[p.r_off + m * p.ldy + n];
    Y[p.y_off + m * p.ldy + n] = v;
  }
}
