#pragma once
// An ops::Device on the process-wide test context, whose buffers carry guard regions: every
// slice it hands out (upload, zeros) sits between two guards of a known pattern, checked at
// every download and when the harness goes away, so a kernel that writes past the end (or
// before the start) of any of its buffers fails the test that ran it, as llama.cpp's
// test-backend-ops checks. Bindings carry the slice's own range; without robust buffer access a
// stray write lands in the guard instead of in a neighbour that nobody reads.
#include "model/ops/device.h"
#include "tests/testutil.h"

#include <string>
#include <vector>

namespace haptic::test {

struct VkHarness {
  ops::Device dev{vk()};
  hvk::Recorder& rec = dev.rec();
  ops::Gpu& gpu = dev.gpu();

  VkHarness() = default;
  VkHarness(const VkHarness&) = delete;
  VkHarness& operator=(const VkHarness&) = delete;
  ~VkHarness() { check_guards(); }

  hvk::Slice upload(const std::vector<float>& v) { return upload_bytes(v.data(), v.size() * sizeof(float)); }
  hvk::Slice upload_bytes(const void* p, size_t bytes);
  hvk::Slice zeros(size_t n) { return upload(std::vector<float>(n, 0.f)); }
  // Checks every guard first (a failure names the buffer), then reads.
  std::vector<float> download(const hvk::Slice& s, size_t n);
  // ADD_FAILURE for each guard that changed since its buffer was made; true when none did.
  bool check_guards();

  static constexpr uint32_t kGuardWord = 0x7fbadbadu;  // a NaN no kernel computes
  // Bytes of guard on each side: one storage/texel offset alignment at least, so the slice
  // between them stays bindable.
  VkDeviceSize guard_bytes();

 private:
  struct Guarded {
    hvk::Slice whole, inner;
    size_t index;  // the n-th buffer the test made (a failure names it)
  };
  std::vector<Guarded> guarded_;
};

}  // namespace haptic::test
