#pragma once
// The network as the program sees it: load weights once, run windows. Two backends with the
// same outputs: the CPU reference path (Eigen) and Vulkan.
#include "engine/context.h"
#include "model/io/weights.h"
#include "model/mano/mano_model.h"
#include "model/network_io.h"

#include <memory>
#include <optional>
#include <string>

namespace haptic {

enum class Backend { Cpu, Vulkan };
Backend parse_backend(const std::string& s);  // "cpu" | "vulkan", else InputError
const char* backend_name(Backend b);

struct NetworkOptions {
  Backend backend = Backend::Vulkan;
  hvk::ContextOptions device;   // which Vulkan device
  bool f16_weights = false;     // round float32 matmul weights to fp16 on the device
  bool profile = false;         // per-dispatch GPU timings (Vulkan)
};

class Network {
 public:
  virtual ~Network() = default;
  virtual const ModelConfig& config() const = 0;
  // One window of B clips × T frames (SPEC §1). Features (feat_crop, feat_full) only when asked.
  virtual NetOutputs run(const WindowInput& in, bool want_features) = 0;
  // "cpu (Eigen, 2 threads)" or the Vulkan device's name.
  virtual std::string device_name() const = 0;
  // Device memory, bytes (all 0 on the CPU): in use by the weights and by the last window's
  // activations and scratch, and held in arena blocks (in use plus each block's unused tail).
  struct DeviceMemory {
    uint64_t weights = 0, activations = 0, reserved = 0;
  };
  virtual DeviceMemory device_memory() const { return {}; }
};

// With a hand model, every window also runs MANO on its outputs (pred_vertices,
// pred_keypoints_3d, pred_keypoints_2d); on Vulkan inside the same recorded window.
std::unique_ptr<Network> make_network(const Weights& w, const NetworkOptions& o,
                                      const ManoModel* mano = nullptr);

// The hand model a weight file carries (its mano.* tensors), if any.
std::optional<ManoModel> mano_from_weights(const Weights& w);

}  // namespace haptic
