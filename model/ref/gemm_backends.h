#pragma once
// The GEMM libraries the CPU path can run its products on. gemm_table.h measures them per
// shape on the machine and gemm.h dispatches to the fastest; each one here computes the same
// product Y (M,N) = X (M,K) · Wᵀ + beta·Y (W (N,K) row-major, PyTorch's Linear layout).
#include <array>
#include <string>

namespace haptic::ref {

enum class GemmBackend { OpenBlas, Blis, OneDnn, Eigen };
constexpr int kGemmBackends = 4;
constexpr std::array<GemmBackend, kGemmBackends> kAllGemmBackends = {
    GemmBackend::OpenBlas, GemmBackend::Blis, GemmBackend::OneDnn, GemmBackend::Eigen};

// "openblas", "blis", "onednn", "eigen": the names HAPTIC_CPU_GEMM and the table use.
const char* gemm_backend_name(GemmBackend b);
// The backend of a name, or false.
bool gemm_backend_from_name(const std::string& name, GemmBackend& b);

// Whether the backend can run here: BLIS is opened at run time (libblis.so.4, optional).
bool gemm_backend_available(GemmBackend b);
// Library and version ("OpenBLAS 0.3.21 (Zen kernels)", "BLIS 0.9.0 (zen3)", "oneDNN 2.6.3",
// "Eigen 3.4"), or why it is unavailable.
std::string gemm_backend_version(GemmBackend b);

// Products below this many multiply-adds run on one thread: waking a second costs more than
// it saves on a quiet machine (≤ 0.2 ms a product, the decoder's M = 8 ones), and where other
// processes hold the cores every parallel region waits out a scheduler slice (4-8 ms measured
// for an 8x512x1024 product under a parallel build, against 0.55 ms serial).
constexpr double kSerialGemmMacs = double(1 << 24);
// Rows rounded up to a power of two: the table's key (the window size changes M only), and what
// decides serial or threaded, so that one key has one mode.
inline int gemm_row_class(int M) {
  int p = 1;
  while (p < M && p < (1 << 30)) p <<= 1;
  return p;
}
inline bool gemm_runs_serial(int M, int N, int K) {
  return double(gemm_row_class(M)) * N * K < kSerialGemmMacs;
}

// OpenMP's thread count set to 1 for the calling thread while it lives (an ICV of its data
// environment, which OpenBLAS's split, oneDNN and Eigen all read): a serial product.
struct OneOmpThread {
  int was;
  OneOmpThread();
  ~OneOmpThread();
  OneOmpThread(const OneOmpThread&) = delete;
  OneOmpThread& operator=(const OneOmpThread&) = delete;
};

// Whether the backend can run in that mode: BLIS only threaded (its thread count is
// process-wide, not per call).
bool gemm_backend_runs(GemmBackend b, bool serial);

// The product on one backend, on the calling thread (serial) or on the process's OpenMP thread
// count (omp_get_max_threads()). M, N, K > 0 (gemm.h handles the empty cases).
void gemm_nt_on(GemmBackend b, bool serial, const float* X, int ldx, const float* W, int ldw,
                float* Y, int ldy, int M, int N, int K, float beta);

// The OpenBLAS kernel family in use ("Zen", "Haswell", "SkylakeX", ...).
std::string openblas_core();

// Each backend's own file.
void gemm_nt_openblas(const float* X, int ldx, const float* W, int ldw, float* Y, int ldy, int M,
                      int N, int K, float beta);
bool blis_available();
std::string blis_version();
void gemm_nt_blis(const float* X, int ldx, const float* W, int ldw, float* Y, int ldy, int M, int N,
                  int K, float beta);
std::string onednn_version();
void gemm_nt_onednn(const float* X, int ldx, const float* W, int ldw, float* Y, int ldy, int M,
                    int N, int K, float beta);

}  // namespace haptic::ref
