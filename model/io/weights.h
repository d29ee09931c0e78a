#pragma once
// The network's weights as the engine uses them: tensors named exactly as the official
// state_dict keys (backbone.*, mano_head.*, mano.*) plus the configuration.
#include "model/config.h"
#include "model/io/array.h"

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
Weights load_weights(const std::string& path);
void save_weights(const std::string& path, const Weights& w, DType dtype);

}  // namespace haptic
