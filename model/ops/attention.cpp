#include "model/ops/ops.h"

#include <stdexcept>
#include <string>

namespace haptic::ops {

namespace {
struct AttnPush {
  uint32_t batch, heads, Lq, Lk, dh, q_off, k_off, v_off, o_off, ldq, ldk, ldv, ldo;
  float scale;
};
constexpr int kMaxHeadDim = 256;  // DH_MAX of kernels/attention.comp
}  // namespace

void attention(Gpu& g, const Attention& a, const char* label) {
  if (a.dh > kMaxHeadDim)
    throw std::invalid_argument("attention: head dimension " + std::to_string(a.dh) +
                                " exceeds the kernel's " + std::to_string(kMaxHeadDim));
  const uint32_t inner = static_cast<uint32_t>(a.heads * a.dh);
  const hvk::Pipeline& p = g.pipeline("attention", 4, sizeof(AttnPush), {64u, 64u});
  AttnPush push{static_cast<uint32_t>(a.batch), static_cast<uint32_t>(a.heads),
                static_cast<uint32_t>(a.Lq), static_cast<uint32_t>(a.Lk),
                static_cast<uint32_t>(a.dh), a.q_off, a.k_off, a.v_off, a.o_off,
                a.ldq ? a.ldq : inner, a.ldk ? a.ldk : inner, a.ldv ? a.ldv : inner,
                a.ldo ? a.ldo : inner, a.scale};
  // A workgroup per query row and head.
  uint64_t n = static_cast<uint64_t>(a.batch) * a.heads * a.Lq;
  g.dispatch_1d(p, {hvk::in(a.q), hvk::in(a.k), hvk::in(a.v), hvk::out(a.o)}, &push,
                sizeof(push), n, 1, label);
}

}  // namespace haptic::ops
