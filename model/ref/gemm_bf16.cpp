#include "model/ref/gemm_bf16.h"

#include "model/io/array.h"
#include "model/ref/bf16.h"
#include "model/ref/gemm.h"

#include <cstdlib>
#include <optional>
#include <vector>

namespace haptic::ref {

const char* bf16_gemm_name(Bf16Gemm g) { return g == Bf16Gemm::OneDnn ? "onednn" : "emulated"; }

Bf16Gemm choose_bf16_gemm(const char* forced, CpuBf16 native, bool onednn_ok) {
  if (forced && *forced && std::string(forced) != "auto") {
    const std::string f = forced;
    if (f == "emulated") return Bf16Gemm::Emulated;
    if (f != "onednn") throw InputError("HAPTIC_BF16_GEMM='" + f + "': expected auto, onednn or emulated");
    if (!onednn_ok)
      throw InputError("HAPTIC_BF16_GEMM=onednn: this oneDNN has no bf16 matmul on this CPU (oneDNN 2.6 "
                       "needs AVX-512); use emulated");
    return Bf16Gemm::OneDnn;
  }
  return native != CpuBf16::None && onednn_ok ? Bf16Gemm::OneDnn : Bf16Gemm::Emulated;
}

Bf16Gemm bf16_gemm() {
  static const Bf16Gemm g = choose_bf16_gemm(std::getenv("HAPTIC_BF16_GEMM"), cpu_native_bf16(),
                                             onednn_bf16_supported());
  return g;
}

Bf16Weight::Bf16Weight(const float* W, int N, int K, int m_hint, Bf16Gemm way)
    : n_(N), k_(K), way_(way) {
  if (way == Bf16Gemm::OneDnn) {
    packed_.reset(onednn_pack_bf16(W, N, K, m_hint));
  } else {
    rounded_.resize(size_t(N) * K);
    round_rows_bf16(W, K, rounded_.data(), K, N, K);
  }
}

Bf16Weight::~Bf16Weight() = default;

size_t Bf16Weight::bytes() const {
  return packed_ ? onednn_packed_bytes(*packed_) : rounded_.size() * sizeof(float);
}

namespace {

// The rounded activation, kept per thread (a fresh page costs more than the rounding).
float* rounded_scratch(size_t n) {
  thread_local FloatBuffer s;
  if (s.size() < n) s.resize(n);
  return s.data();
}

}  // namespace

void Bf16Weight::gemm(const float* X, int ldx, float* Y, int ldy, int M, float beta) const {
  if (M <= 0 || n_ <= 0) return;
  if (packed_) {
    // Small products on the calling thread, as the float32 ones (gemm_backends.h: a parallel
    // region costs a scheduler slice on a busy machine, 8 ms measured for 8x128x128).
    std::optional<OneOmpThread> one;
    if (gemm_runs_serial(M, n_, k_)) one.emplace();
    onednn_gemm_bf16(*packed_, X, ldx, Y, ldy, M, beta);
    return;
  }
  float* xr = rounded_scratch(size_t(M) * k_);
  round_rows_bf16(X, ldx, xr, k_, M, k_);
  gemm_nt(xr, k_, rounded_.data(), k_, Y, ldy, M, n_, k_, beta);
}

}  // namespace haptic::ref
