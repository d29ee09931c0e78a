#include "model/network.h"

#include "model/network_vk.h"
#include "model/ref/network_ref.h"

#include <thread>

namespace haptic {

Backend parse_backend(const std::string& s) {
  if (s == "cpu") return Backend::Cpu;
  if (s == "vulkan") return Backend::Vulkan;
  throw InputError("--backend: '" + s + "' is not a backend (expected vulkan or cpu)");
}

const char* backend_name(Backend b) { return b == Backend::Cpu ? "cpu" : "vulkan"; }

namespace {
class NetworkCpu : public Network {
 public:
  explicit NetworkCpu(const Weights& w) : net_(w) {}
  const ModelConfig& config() const override { return net_.config(); }
  NetOutputs run(const WindowInput& in, bool want_features) override {
    NetOutputs out = net_.run(in, want_features);
    return out;
  }
  std::string device_name() const override {
    return "cpu (Eigen, " + std::to_string(std::thread::hardware_concurrency()) + " threads)";
  }

 private:
  ref::RefNetwork net_;
};
}  // namespace

std::unique_ptr<Network> make_network(const Weights& w, const NetworkOptions& o) {
  if (o.backend == Backend::Cpu) return std::make_unique<NetworkCpu>(w);
  return std::make_unique<NetworkVk>(w, o);
}

}  // namespace haptic
