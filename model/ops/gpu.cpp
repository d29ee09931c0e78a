#include "model/ops/ops.h"

#include "kernels/embedded.h"

#include <algorithm>

namespace haptic::ops {

Gpu::Gpu(hvk::Context& c, hvk::PipelineCache& p, hvk::Recorder& r, hvk::Arena& scratch)
    : ctx(c), pipes(p), rec(r), dummy(scratch.alloc(16)) {}

const hvk::Pipeline& Gpu::pipeline(const char* shader, uint32_t bindings, uint32_t push_bytes,
                                   std::initializer_list<uint32_t> spec, uint32_t texel_mask) {
  return pipes.get(shader, kernels::get(shader).code(), bindings, push_bytes,
                   std::span<const uint32_t>(spec.begin(), spec.size()), texel_mask);
}

bool Gpu::texels_fit(const Slice& s, uint32_t texel_bytes) const {
  const auto& lim = ctx.limits();
  return ctx.info().texel_buffers && s.offset % lim.minTexelBufferOffsetAlignment == 0 && s.size >= texel_bytes &&
         s.size / texel_bytes <= lim.maxTexelBufferElements;
}

uint32_t Gpu::local_1d(uint32_t preferred) const {
  const auto& lim = ctx.limits();
  const uint32_t cap = std::min({preferred, lim.maxComputeWorkGroupInvocations, lim.maxComputeWorkGroupSize[0]});
  uint32_t l = 1;
  while (l * 2 <= cap) l *= 2;
  return l;
}

void Gpu::dispatch_1d(const hvk::Pipeline& p, std::initializer_list<hvk::Binding> b,
                      const void* push, uint32_t push_bytes, uint64_t n, uint32_t local,
                      const char* label) {
  uint64_t groups = (n + local - 1) / local;
  uint64_t limit = ctx.limits().maxComputeWorkGroupCount[0];
  uint32_t gx = static_cast<uint32_t>(std::min<uint64_t>(groups, limit));
  uint32_t gy = static_cast<uint32_t>((groups + gx - 1) / std::max<uint32_t>(gx, 1));
  rec.dispatch(p, b, push, push_bytes, std::max<uint32_t>(gx, 1), std::max<uint32_t>(gy, 1), 1,
               label);
}

}  // namespace haptic::ops
