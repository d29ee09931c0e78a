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

// The arithmetic of the network's matrix products (`--precision`). Each backend implements
// some; make_network refuses the others rather than computing another precision silently:
//   F32  both backends;
//   F16  Vulkan: matmul weights rounded to fp16 on the device (float32 sums);
//   Bf16 cpu: the ViT's and decoder's products in bf16 with float32 sums (model/ref/gemm_bf16.h).
enum class Precision { F32, F16, Bf16 };
Precision parse_precision(const std::string& s);  // "f32" | "f16" | "bf16", else InputError
const char* precision_name(Precision p);
// InputError, naming what does, where the backend does not implement the precision.
void check_precision(Backend b, Precision p);

struct NetworkOptions {
  Backend backend = Backend::Vulkan;
  hvk::ContextOptions device;   // which Vulkan device
  Precision precision = Precision::F32;
  bool f16_weights = false;     // the same as precision F16 (its older spelling, Vulkan only)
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
