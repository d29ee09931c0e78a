#include "tests/vk_harness.h"

#include <algorithm>
#include <cstring>

namespace haptic::test {

VkDeviceSize VkHarness::guard_bytes() {
  const auto& lim = dev.ctx().limits();
  return std::max<VkDeviceSize>({256, lim.minStorageBufferOffsetAlignment, lim.minTexelBufferOffsetAlignment});
}

namespace {
uint8_t pattern_byte(size_t i) {
  const uint32_t w = VkHarness::kGuardWord;
  return uint8_t(w >> (8 * (i % 4)));
}
}  // namespace

hvk::Slice VkHarness::upload_bytes(const void* p, size_t bytes) {
  const VkDeviceSize g = guard_bytes(), total = g + (bytes + 3) / 4 * 4 + g;
  std::vector<uint8_t> fill(total);
  for (size_t i = 0; i < fill.size(); ++i) fill[i] = pattern_byte(i);
  std::memcpy(fill.data() + g, p, bytes);
  const hvk::Slice whole = dev.upload_bytes(fill.data(), fill.size());
  const hvk::Slice inner = whole.sub(g, bytes);
  guarded_.push_back({whole, inner, guarded_.size()});
  return inner;
}

bool VkHarness::check_guards() {
  bool ok = true;
  for (const Guarded& b : guarded_) {
    std::vector<uint8_t> got(b.whole.size);
    dev.xfer().download(b.whole, got.data(), got.size());
    const size_t g = size_t(guard_bytes()), end = g + size_t(b.inner.size);
    // How far a stray write reached: the farthest changed byte on each side.
    size_t changed = 0, before = 0, past = 0;
    for (size_t i = 0; i < got.size(); ++i)
      if ((i < g || i >= end) && got[i] != pattern_byte(i)) {
        ++changed;
        if (i < g) before = std::max(before, g - i);
        else past = std::max(past, i - end + 1);
      }
    if (changed) {
      ok = false;
      ADD_FAILURE() << "buffer #" << b.index << " (" << b.inner.size << " bytes): " << changed
                    << " guard bytes written (" << before << " bytes before its start, " << past
                    << " bytes past its end): a kernel wrote out of bounds";
    }
  }
  return ok;
}

std::vector<float> VkHarness::download(const hvk::Slice& s, size_t n) {
  check_guards();
  return dev.download(s, n);
}

}  // namespace haptic::test
