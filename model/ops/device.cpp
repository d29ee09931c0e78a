#include "model/ops/device.h"

#include "model/ops/kernel_self_check.h"

namespace haptic::ops {

Device::Device(const hvk::ContextOptions& options)
    : owned_(std::make_unique<hvk::Context>(options)), ctx_(owned_.get()) {
  init(true);
  self_check(*this);  // once per device and process: a kernel that disagrees is not used
}

Device::Device(hvk::Context& ctx) : ctx_(&ctx) { init(false); }

void Device::init(bool persist) {
  pipes_ = persist ? std::make_unique<hvk::PipelineCache>(*ctx_)
                   : std::make_unique<hvk::PipelineCache>(*ctx_, "");
  rec_ = std::make_unique<hvk::Recorder>(*ctx_);
  arena_ = std::make_unique<hvk::Arena>(*ctx_, 64ull << 20);
  xfer_ = std::make_unique<hvk::Transfer>(*ctx_);
  gpu_ = std::make_unique<Gpu>(*ctx_, *pipes_, *rec_, *arena_);
}

Slice Device::upload(const std::vector<float>& v) { return upload_bytes(v.data(), v.size() * sizeof(float)); }

Slice Device::upload_bytes(const void* p, size_t bytes) {
  Slice s = arena_->alloc(bytes);
  xfer_->upload(s, p, bytes);
  return s;
}

Slice Device::zeros(size_t n) { return upload(std::vector<float>(n, 0.f)); }

std::vector<float> Device::download(const Slice& s, size_t n) {
  std::vector<float> v(n);
  xfer_->download(s, v.data(), n * sizeof(float));
  return v;
}

}  // namespace haptic::ops
