#pragma once
// The whole window on Vulkan: the 2·B·T backbone images, the decoder and the readout recorded
// into one command buffer, every intermediate in device buffers. Only the normalised images go
// up and the outputs come down.
#include "model/decoder_vk.h"
#include "model/mano_vk.h"
#include "model/network.h"
#include "model/vit_vk.h"

#include <memory>

namespace haptic {

class NetworkVk : public Network {
 public:
  NetworkVk(const Weights& w, const NetworkOptions& o, const ManoModel* mano = nullptr);
  const ModelConfig& config() const override { return c_; }
  NetOutputs run(const WindowInput& in, bool want_features) override;
  std::string device_name() const override;
  DeviceMemory device_memory() const override;
  const std::vector<hvk::DispatchTiming>& last_timings() const;

 private:
  ModelConfig c_;
  std::unique_ptr<ops::Device> dev_;
  std::unique_ptr<hvk::Arena> weights_, acts_;
  std::unique_ptr<VitVk> vit_;
  std::unique_ptr<DecoderVk> dec_;
  std::unique_ptr<ManoVk> mano_;
  VkLinear readout_;  // decpose | decshape | deccam | decaux stacked, init buffers in the bias
};

}  // namespace haptic
