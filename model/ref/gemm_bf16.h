#pragma once
// The CPU path's bf16 matrix product: Y (M,N) = bf16(X) · bf16(W)ᵀ + beta·Y, every product of
// two bf16 numbers summed in float32, float32 out (what AMX and AVX512-BF16 compute). Two ways,
// chosen once per process:
//   - onednn: oneDNN's bf16 matmul, the weights converted and packed once at load in the
//     layout its kernels want (format_tag::any, reordered from plain bf16). Taken where the CPU
//     has native bf16 (cpu_native_bf16()). oneDNN 2.6 has no bf16 matmul at all below AVX-512
//     (AVX2-only CPUs), and on AVX-512 without bf16 units it emulates them.
//   - emulated: the same bf16 values held as float32 (exact), multiplied by the float32 GEMM
//     of the table (gemm.h). A product of two bf16 numbers (8-bit significands) is exact in
//     float32, so this differs from the native units only in the order of the float32 sums:
//     the same numbers, at the float32 path's speed. Taken on CPUs without native bf16.
// The inputs are rounded by our own code (bf16.h) in both, so every machine multiplies the
// same bf16 numbers. HAPTIC_BF16_GEMM=onednn|emulated forces one (the tests run both).
#include "model/io/huge_pages.h"
#include "model/ref/cpu_isa.h"

#include <memory>
#include <string>

namespace haptic::ref {

enum class Bf16Gemm { OneDnn, Emulated };
const char* bf16_gemm_name(Bf16Gemm g);  // "onednn", "emulated"

// The rule alone: `forced` is HAPTIC_BF16_GEMM (null when unset or "auto"), `onednn_ok` whether
// oneDNN runs bf16 matmuls here; an unknown name, or onednn forced where it cannot, throws
// InputError.
Bf16Gemm choose_bf16_gemm(const char* forced, CpuBf16 native, bool onednn_ok);
// Whether this oneDNN creates a bf16 matmul on this CPU (tried once).
bool onednn_bf16_supported();
// The way in use, chosen on first use.
Bf16Gemm bf16_gemm();

// One layer's weight W (N,K) (PyTorch's Linear layout) in bf16, converted once. `m_hint`: the
// rows the layer usually multiplies, for the packed layout (oneDNN picks its blocking per
// shape; other row counts reuse it, or fall back to plain weights where a kernel refuses it).
class Bf16Weight {
 public:
  Bf16Weight(const float* W, int N, int K, int m_hint, Bf16Gemm way);
  ~Bf16Weight();
  Bf16Weight(const Bf16Weight&) = delete;
  Bf16Weight& operator=(const Bf16Weight&) = delete;

  int rows() const { return n_; }
  int cols() const { return k_; }
  Bf16Gemm way() const { return way_; }
  size_t bytes() const;  // memory the converted weight holds

  // Y (M,N) = bf16(X (M,K)) · Wᵀ + beta·Y; ld* count elements between rows.
  void gemm(const float* X, int ldx, float* Y, int ldy, int M, float beta) const;

  struct Packed;  // oneDNN's memory (gemm_bf16_onednn.cpp)
  struct PackedDelete {
    void operator()(Packed* p) const;
  };

 private:
  int n_, k_;
  Bf16Gemm way_;
  FloatBuffer rounded_;             // emulated: bf16 values as float32, (N,K)
  std::unique_ptr<Packed, PackedDelete> packed_;  // onednn
};

// gemm_bf16_onednn.cpp: the packed weight and its product.
Bf16Weight::Packed* onednn_pack_bf16(const float* W, int N, int K, int m_hint);
size_t onednn_packed_bytes(const Bf16Weight::Packed& p);
void onednn_gemm_bf16(const Bf16Weight::Packed& p, const float* X, int ldx, float* Y, int ldy, int M,
                      float beta);

}  // namespace haptic::ref
