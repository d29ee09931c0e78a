#include "model/ops/ops.h"

namespace haptic::ops {

namespace {
struct EwPush {
  uint32_t n, cols;
  float alpha;
  uint32_t x_off, y_off, o_off;
};
enum Op : uint32_t { kAdd = 0, kAddRow = 1, kScale = 2, kAddRowTo = 3 };

void run(Gpu& g, Op op, const Slice& x, const Slice& y, const Slice& o, uint64_t n, uint32_t cols,
         float alpha, const char* label) {
  const uint32_t local = g.local_1d(256);
  const hvk::Pipeline& p = g.pipeline("elementwise", 3, sizeof(EwPush), {local, op});
  EwPush push{static_cast<uint32_t>(n), cols, alpha, 0, 0, 0};
  // The hazard tracker is told what the shader may access, not what this OP does: X and Out are
  // writable in the one SPIR-V module every OP shares, and synchronization validation judges by
  // that. So the in-place OPs bind X as Out too (never the shared dummy, which every dispatch
  // would then "write"), and y = X + v marks X written (a barrier more, never a race).
  const Slice& dst = op == kAddRowTo ? o : x;
  g.dispatch_1d(p, {hvk::out(x), hvk::in(y), hvk::out(dst)}, &push, sizeof(push), n, local, label);
}
}  // namespace

void add(Gpu& g, const Slice& x, const Slice& y, uint64_t n, const char* label) {
  run(g, kAdd, x, y, x, n, 1, 0.f, label);
}
void add_row(Gpu& g, const Slice& x, const Slice& v, int rows, int cols, const char* label) {
  run(g, kAddRow, x, v, x, static_cast<uint64_t>(rows) * cols, cols, 0.f, label);
}
void add_row_to(Gpu& g, const Slice& x, const Slice& v, const Slice& out, int rows, int cols,
                const char* label) {
  run(g, kAddRowTo, x, v, out, static_cast<uint64_t>(rows) * cols, cols, 0.f, label);
}
void scale(Gpu& g, const Slice& x, float alpha, uint64_t n, const char* label) {
  run(g, kScale, x, g.dummy, x, n, 1, alpha, label);
}

}  // namespace haptic::ops
