#pragma once
// The CPU path's matrix product, on the GEMM library that is fastest on this machine for each
// shape (gemm_table.h measures OpenBLAS, BLIS, oneDNN and Eigen and caches the choice per
// machine). HAPTIC_CPU_GEMM=openblas|blis|onednn|eigen runs every product on one of them.
#include "model/ref/gemm_backends.h"

#include <optional>
#include <string>

namespace haptic::ref {

// Y (M,N) = X (M,K) · Wᵀ + beta·Y with W (N,K) row-major (PyTorch's Linear layout);
// ld* count elements between rows.
void gemm_nt(const float* X, int ldx, const float* W, int ldw, float* Y, int ldy, int M, int N,
             int K, float beta);

// The backend gemm_nt uses for this shape (measuring it if it is new).
GemmBackend gemm_backend_for(int M, int N, int K);
// The backend HAPTIC_CPU_GEMM forces, if any (an unknown or unavailable name throws InputError).
std::optional<GemmBackend> forced_gemm_backend();

// "GEMM per shape from OpenBLAS 0.3.21 (Zen kernels), BLIS 0.9.0 (zen3 kernels), oneDNN 2.6.3,
// Eigen 3.4 (avx2), 2 threads, avx2 kernels", or the one HAPTIC_CPU_GEMM forces.
std::string gemm_description();

}  // namespace haptic::ref
