#pragma once
// An ops::Device on the process-wide test context.
#include "model/ops/device.h"
#include "tests/testutil.h"

namespace haptic::test {

struct VkHarness {
  ops::Device dev{vk()};
  hvk::Recorder& rec = dev.rec();
  ops::Gpu& gpu = dev.gpu();
  hvk::Slice upload(const std::vector<float>& v) { return dev.upload(v); }
  hvk::Slice upload_bytes(const void* p, size_t bytes) { return dev.upload_bytes(p, bytes); }
  hvk::Slice zeros(size_t n) { return dev.zeros(n); }
  std::vector<float> download(const hvk::Slice& s, size_t n) { return dev.download(s, n); }
};

}  // namespace haptic::test
