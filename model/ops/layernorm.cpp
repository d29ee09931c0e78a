#include "model/ops/ops.h"

namespace haptic::ops {

namespace {
struct LnPush {
  uint32_t rows, cols;
  float eps;
  uint32_t x_off, y_off, ldx, ldy;
};
}  // namespace

void layernorm(Gpu& g, const Slice& x, const Slice& gamma, const Slice& beta, const Slice& y,
               int rows, int cols, float eps, uint32_t x_off, uint32_t y_off, uint32_t ldx,
               uint32_t ldy, const char* label) {
  // A workgroup per row; 256 lanes is enough for 1280 columns and small rows waste little.
  uint32_t local = cols >= 256 ? 256 : cols >= 64 ? 64 : 32;
  const hvk::Pipeline& p = g.pipeline("layernorm", 4, sizeof(LnPush), {local});
  LnPush push{static_cast<uint32_t>(rows), static_cast<uint32_t>(cols), eps, x_off, y_off,
              ldx ? ldx : static_cast<uint32_t>(cols), ldy ? ldy : static_cast<uint32_t>(cols)};
  uint32_t limit = g.ctx.limits().maxComputeWorkGroupCount[0];
  uint32_t gx = std::min<uint32_t>(rows, limit), gy = (rows + gx - 1) / gx;
  g.rec.dispatch(p, {hvk::in(x), hvk::in(gamma), hvk::in(beta), hvk::out(y)}, &push, sizeof(push),
                 gx, gy, 1, label);
}

}  // namespace haptic::ops
