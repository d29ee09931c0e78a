#pragma once
// bfloat16 conversions done by our own code, so the bf16 path's inputs are the same bits on
// every machine whatever oneDNN does on it: float32 to bf16 rounds to nearest, ties to even
// (what AVX512-BF16's VCVTNEPS2BF16 and PyTorch do); a NaN stays a (quiet) NaN.
#include <cstdint>
#include <cstring>

namespace haptic::ref {

inline uint16_t bf16_bits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  if ((u & 0x7fffffffu) > 0x7f800000u) return uint16_t((u >> 16) | 0x40u);  // NaN: keep it one
  u += 0x7fffu + ((u >> 16) & 1u);  // ties to even; overflow to inf is the right rounding
  return uint16_t(u >> 16);
}

inline float bf16_to_float(uint16_t b) {
  const uint32_t u = uint32_t(b) << 16;
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

// f rounded to the nearest bf16 value, kept as a float32 (exact: bf16 is float32's top half).
inline float round_bf16(float f) { return bf16_to_float(bf16_bits(f)); }

// Row by row, so strided inputs (an activation with its leading dimension) convert too; rows
// split over the process's OpenMP threads when large.
void round_rows_bf16(const float* X, int ldx, float* Y, int ldy, int rows, int cols);
void rows_to_bf16(const float* X, int ldx, uint16_t* Y, int ldy, int rows, int cols);

}  // namespace haptic::ref
