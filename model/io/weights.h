#pragma once
// The network's weights as the engine uses them: tensors named exactly as the official
// state_dict keys (backbone.*, mano_head.*, mano.*) plus the configuration.
#include "model/config.h"
#include "model/io/array.h"
#include "model/io/config_yaml.h"

#include <string>
#include <vector>

namespace haptic {

struct Weights {
  ModelConfig config;
  ArrayMap tensors;   // F32 or F16 as stored
  std::string source; // file it came from, for messages

  bool has(const std::string& key) const { return tensors.count(key) != 0; }
  // Throws InputError naming the file and the key when absent.
  const Array& get(const std::string& key) const;
  // The same, and an InputError naming the file, the key and both shapes unless the tensor
  // has exactly `shape`: what a backend checks as it takes each weight.
  const Array& get(const std::string& key, const std::vector<int64_t>& shape) const;
  std::vector<float> f32(const std::string& key) const { return get(key).to_f32(); }
};

struct TensorSpec {
  std::string key;
  std::vector<int64_t> shape;
};

// The tensors inference needs for this configuration, with their shapes (mano.* not included).
std::vector<TensorSpec> expected_tensors(const ModelConfig& c);

// Reads a .safetensors file; its metadata configures the model; every expected tensor is
// checked (missing ones and wrong shapes are errors naming the key and both shapes).
// Unexpected keys (neither expected, nor mano.*, nor a known-unused official key) are errors too.
// A PyTorch checkpoint (.ckpt) is refused with the `haptic convert` command that converts it.
Weights load_weights(const std::string& path);
// What load_weights checks that needs only the file's header (a checkpoint, a file cut short,
// no configuration, a missing or misshapen tensor), in milliseconds whatever the file's size:
// commands check their weights with it before minutes of hand tracking. The configuration.
ModelConfig check_weights_file(const std::string& path);
// dtype F32 or F16 applies to the network's floating tensors; mano.* and integer tensors are
// written as they are. Atomic.
void save_weights(const std::string& path, const Weights& w, DType dtype);

// What load_weights checks on the tensors: every expected tensor present with its shape, and no
// unexpected key (mano.* and the known-unused official keys are allowed). InputError naming
// the keys and shapes otherwise.
void check_weight_keys(const ArrayMap& tensors, const ModelConfig& c, const std::string& where);

// Checkpoint keys that inference never needs and a weight file does not carry: the
// discriminator, the shared background backbone's second copy, the ActNorm flag, optimizer
// and EMA state.
bool is_training_only_key(const std::string& key);

// The configuration of a state_dict: every dimension from tensor shapes; head counts and the
// training window from `hints` (a config.yaml, the checkpoint's hyper_parameters, options),
// else the released defaults (ViT 16 heads; decoder 8 x 64; window 8), which are assumed only
// at the released widths (ViT 1280, decoder inner 512): elsewhere a missing head count, or a
// hint that contradicts the shapes, is an InputError naming the tensor and asking for
// --config. Every expected tensor's shape is checked. `notes` receives a line for each value taken from a default.
ModelConfig infer_config(const ArrayMap& tensors, const ConfigHints& hints,
                         const std::string& where, std::vector<std::string>* notes = nullptr);

}  // namespace haptic
