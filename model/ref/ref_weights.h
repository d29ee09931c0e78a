#pragma once
// Weights of the CPU path, converted to float32 once when a network is prepared.
#include "model/io/huge_pages.h"
#include "model/io/weights.h"

#include <cstdint>
#include <string>
#include <vector>

namespace haptic::ref {

struct Linear {
  FloatBuffer w;  // (out, in), as PyTorch stores it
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
