#include "model/ops/ops.h"

namespace haptic::ops {

namespace {
struct Rot6dPush {
  uint32_t n, a_off, lda, per_row;
};
}  // namespace

void rot6d(Gpu& g, const Slice& a, const Slice& R, uint32_t n, uint32_t per_row, uint32_t lda,
           uint32_t a_off) {
  const hvk::Pipeline& p = g.pipeline("rot6d", 2, sizeof(Rot6dPush), {64u});
  Rot6dPush push{n, a_off, lda, per_row};
  g.dispatch_1d(p, {hvk::in(a), hvk::out(R)}, &push, sizeof(push), n, 64, "rot6d");
}

}  // namespace haptic::ops
