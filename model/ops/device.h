#pragma once
// Everything needed to record and run ops on one Vulkan device: the context (owned or
// borrowed), pipeline cache, recorder, an arena and host transfers.
#include "model/ops/ops.h"

#include <memory>
#include <vector>

namespace haptic::ops {

class Device {
 public:
  // Opens the device chosen by `options` (see hvk::ContextOptions); pipelines cached on disk.
  // Runs the kernel self-check (model/ops/kernel_self_check.h) the first time the process
  // opens the device; throws where a kernel family has no variant that agrees with the CPU.
  explicit Device(const hvk::ContextOptions& options = {});
  // Borrows an open context (tests share one per process); pipelines not persisted.
  explicit Device(hvk::Context& ctx);

  hvk::Context& ctx() { return *ctx_; }
  hvk::PipelineCache& pipes() { return *pipes_; }
  hvk::Recorder& rec() { return *rec_; }
  hvk::Arena& arena() { return *arena_; }
  hvk::Transfer& xfer() { return *xfer_; }
  Gpu& gpu() { return *gpu_; }

  Slice upload(const std::vector<float>& v);
  Slice upload_bytes(const void* p, size_t bytes);
  Slice zeros(size_t n);
  std::vector<float> download(const Slice& s, size_t n);

 private:
  void init(bool persist);
  std::unique_ptr<hvk::Context> owned_;
  hvk::Context* ctx_ = nullptr;
  std::unique_ptr<hvk::PipelineCache> pipes_;
  std::unique_ptr<hvk::Recorder> rec_;
  std::unique_ptr<hvk::Arena> arena_;
  std::unique_ptr<hvk::Transfer> xfer_;
  std::unique_ptr<Gpu> gpu_;
};

}  // namespace haptic::ops
