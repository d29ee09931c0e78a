#include "model/ref/bf16.h"

#include <cstddef>

namespace haptic::ref {

void round_rows_bf16(const float* X, int ldx, float* Y, int ldy, int rows, int cols) {
#pragma omp parallel for schedule(static) if (int64_t(rows) * cols > 65536)
  for (int r = 0; r < rows; ++r) {
    const float* x = X + ptrdiff_t(r) * ldx;
    float* y = Y + ptrdiff_t(r) * ldy;
    for (int c = 0; c < cols; ++c) y[c] = round_bf16(x[c]);
  }
}

void rows_to_bf16(const float* X, int ldx, uint16_t* Y, int ldy, int rows, int cols) {
#pragma omp parallel for schedule(static) if (int64_t(rows) * cols > 65536)
  for (int r = 0; r < rows; ++r) {
    const float* x = X + ptrdiff_t(r) * ldx;
    uint16_t* y = Y + ptrdiff_t(r) * ldy;
    for (int c = 0; c < cols; ++c) y[c] = bf16_bits(x[c]);
  }
}

}  // namespace haptic::ref
