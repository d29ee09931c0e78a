#pragma once
// Weights of the CPU path, converted to float32 once when a network is prepared (and the
// matrix products' to bf16 on the bf16 path, model/ref/linear_layer.h).
#include "model/io/huge_pages.h"
#include "model/io/weights.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace haptic::ref {

class Bf16Weight;

struct Linear {
  FloatBuffer w;  // (out, in), as PyTorch stores it; empty once converted to bf16
  std::shared_ptr<const Bf16Weight> bf16;  // the bf16 path's weight (linear_layer.h), or null
  std::vector<float> b;  // (out) or empty
  int out = 0, in = 0;
  const float* bias() const { return b.empty() ? nullptr : b.data(); }
};

struct Norm {
  std::vector<float> g, b;
};

// The tensor `key` as float32, after Weights::get's shape check.
std::vector<float> take(const Weights& w, const std::string& key,
                        const std::vector<int64_t>& shape);

// `<prefix>.weight` (out, in) and, when `bias`, `<prefix>.bias` (out).
Linear take_linear(const Weights& w, const std::string& prefix, int out, int in, bool bias);
// `<prefix>.weight` and `<prefix>.bias`, both (dim).
Norm take_norm(const Weights& w, const std::string& prefix, int dim);

}  // namespace haptic::ref
