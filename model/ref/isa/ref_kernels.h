#pragma once
// The CPU reference path's vectorised kernels as one table per instruction-set level
// (cpu_isa.h). Each ref/isa/*.cpp is compiled once per level with that level's flags (Eigen's
// packets follow them) and exports only its table, haptic_isa_<level>_ref_kernels(); everything
// else in the unit, Eigen's and the standard library's inline code included, is made local to
// it at build time (tools/cmake/isa_unit.cmake), so no AVX code can stand in for a baseline
// copy. ops_ref.cpp and gemm.cpp call through ref_kernels().
#include "model/ref/cpu_isa.h"
#include "model/ref/ops_ref.h"

#include <cstddef>

namespace haptic::ref {

struct RefKernels {
  CpuIsa isa;
  // gemm.h's gemm_nt on Eigen's own GEMM.
  void (*gemm_nt)(const float* X, int ldx, const float* W, int ldw, float* Y, int ldy, int M,
                  int N, int K, float beta);
  // Y = act(Y + b) + R on rows of N (b, R null where absent).
  void (*bias_act_residual)(float* Y, const float* b, int M, int N, Act act, const float* R);
  // Y = R + b (either may be null, not both; R may be Y).
  void (*seed_residual)(float* Y, const float* R, const float* b, int M, int N);
  // Y += gelu(G + b), G overwritten (b may be null).
  void (*add_bias_gelu)(float* G, const float* b, float* Y, int M, int N);
  void (*layernorm)(const float* X, const float* gamma, const float* beta, float* Y, int rows,
                    int cols, float eps);
  void (*attention)(const float* Q, int ldq, const float* K, int ldk, const float* V, int ldv,
                    float* O, int ldo, int batch, int heads, int Lq, int Lk, int dh, float scale);
  void (*gelu)(float* x, int64_t n);
};

// The table of the level in use (cpu_isa()).
const RefKernels& ref_kernels();
// The table of one level; throws std::invalid_argument for a level this build lacks (the caller
// checks cpu_supports before running it).
const RefKernels& ref_kernels(CpuIsa isa);

// Per-thread scratch of at least n floats, 64-byte aligned, valid until the thread's next call
// (one copy for all levels: ops_ref.cpp).
float* scratch(size_t n);

}  // namespace haptic::ref

// The entry points the level units export (C names: the only symbols left global in them).
extern "C" {
const haptic::ref::RefKernels* haptic_isa_baseline_ref_kernels();
const haptic::ref::RefKernels* haptic_isa_avx2_ref_kernels();
const haptic::ref::RefKernels* haptic_isa_avx512_ref_kernels();
}
