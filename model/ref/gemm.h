#pragma once
// The CPU path's matrix product. OpenBLAS (linked by name, never the generic libblas, which
// Debian may point at the netlib reference) where its kernels match the CPU; Eigen's own GEMM
// where they do not (e.g. OPENBLAS_CORETYPE forcing AVX2 kernels on an AVX-512 CPU: Eigen's
// AVX-512 unit, chosen at run time as in cpu_isa.h, is then faster). HAPTIC_CPU_GEMM=openblas|eigen overrides.
#include <string>

namespace haptic::ref {

enum class GemmLib { OpenBlas, Eigen };

// Y (M,N) = X (M,K) · Wᵀ + beta·Y with W (N,K) row-major (PyTorch's Linear layout);
// ld* count elements between rows.
void gemm_nt(const float* X, int ldx, const float* W, int ldw, float* Y, int ldy, int M, int N,
             int K, float beta);

GemmLib gemm_lib();             // chosen once, on first use
void set_gemm_lib(GemmLib lib); // for benchmarks comparing both
// "OpenBLAS 0.3.21 (Cooperlake kernels), 2 threads" or why Eigen was chosen.
std::string gemm_description();
// The OpenBLAS kernel family in use ("Cooperlake", "Haswell", ...).
std::string openblas_core();

}  // namespace haptic::ref
