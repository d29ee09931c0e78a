#include "model/ops/ops.h"

#include "model/ops/kernel_self_check.h"

#include <algorithm>
#include <cstdlib>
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
  AttnPush push{static_cast<uint32_t>(a.batch), static_cast<uint32_t>(a.heads),
                static_cast<uint32_t>(a.Lq), static_cast<uint32_t>(a.Lk),
                static_cast<uint32_t>(a.dh), a.q_off, a.k_off, a.v_off, a.o_off,
                a.ldq ? a.ldq : inner, a.ldk ? a.ldk : inner, a.ldv ? a.ldv : inner,
                a.ldo ? a.ldo : inner, a.scale};
  uint64_t n = static_cast<uint64_t>(a.batch) * a.heads * a.Lq;
  // CPU devices (lavapipe): an invocation per block of query rows, vec4 loads, no barriers
  // (kernels/attention_rows.comp), where every offset and stride allows vec4s.
  const bool vec4s = a.dh % 4 == 0 && push.ldq % 4 == 0 && push.ldk % 4 == 0 &&
                     push.ldv % 4 == 0 && push.ldo % 4 == 0 && a.q_off % 4 == 0 &&
                     a.k_off % 4 == 0 && a.v_off % 4 == 0 && a.o_off % 4 == 0 &&
                     g.texels_fit(a.q, 16) && g.texels_fit(a.k, 16) && g.texels_fit(a.v, 16);
  // HAPTIC_ATTENTION_KERNEL=generic|rows forces one, for benchmarks comparing them.
  const char* force = std::getenv("HAPTIC_ATTENTION_KERNEL");
  // Unforced: what the device's self-check let through, where it ran.
  const bool rows = force ? std::string(force) == "rows"
                          : checked_attention_rows(g.ctx.info(), g.ctx.info().cpu_kernels);
  if (rows && vec4s) {
    // Query rows per invocation: each key and value load serves that many. Measured on the ViT
    // window (16 heads, 192 queries and keys, d80; % of the FMA-peak shader): 1: 1.3, 4: 4.7,
    // 8: 10, 12: 11, 16: 14, 24: 13 (the register blocks spill). The decoder's 8 frames
    // (8 queries, 8 keys): 4: 7.9, 8: 5.6 (too few invocations left for the threads).
    // With Q, K and V read as texels (one run, 4 ViT images, lavapipe peak 84-86 GFLOP/s):
    // 16: 30 %, 8: 19 %, 4: 17 %; the decoder's 1-query cross-attention 3.6 % (1-2.2 % before).
    const uint32_t tq = a.Lq >= 64 ? 16 : uint32_t(std::min(a.Lq, 4));
    const uint64_t blocks = (uint64_t(a.Lq) + tq - 1) / tq;
    // Q, K and V as texel buffers (kernels/attention_rows.comp).
    constexpr VkFormat kVec4 = VK_FORMAT_R32G32B32A32_SFLOAT;
    const hvk::Pipeline& p =
        g.pipeline("attention_rows", 4, sizeof(AttnPush), {8u, uint32_t(a.dh / 4), tq}, 0b0111u);
    g.dispatch_1d(p, {hvk::in_texels(a.q, kVec4), hvk::in_texels(a.k, kVec4), hvk::in_texels(a.v, kVec4), hvk::out(a.o)},
                  &push, sizeof(push), uint64_t(a.batch) * a.heads * blocks, 8, label);
    return;
  }
  // A workgroup per query row and head.
  const hvk::Pipeline& p = g.pipeline("attention", 4, sizeof(AttnPush), {64u, 64u});
  g.dispatch_1d(p, {hvk::in(a.q), hvk::in(a.k), hvk::in(a.v), hvk::out(a.o)}, &push,
                sizeof(push), n, 1, label);
}

}  // namespace haptic::ops
