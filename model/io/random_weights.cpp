#include "model/io/random_weights.h"

#include <cmath>
#include <random>

namespace haptic {

std::vector<float> uniform_floats(size_t n, uint64_t seed, float lo, float hi) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> d(lo, hi);
  std::vector<float> v(n);
  for (auto& x : v) x = d(rng);
  return v;
}

Weights random_weights(const ModelConfig& c, uint64_t seed) {
  Weights w;
  w.config = c;
  w.source = "random weights (seed " + std::to_string(seed) + ")";
  std::mt19937_64 rng(seed);
  for (const TensorSpec& s : expected_tensors(c)) {
    Array a;
    a.shape = s.shape;
    std::vector<float> v(static_cast<size_t>(a.numel()));
    const bool norm_gain = s.key.find("norm") != std::string::npos && s.key.ends_with(".weight");
    double fan = 1;
    for (size_t i = 1; i < s.shape.size(); ++i) fan *= double(s.shape[i]);
    const double bound = s.key.ends_with(".weight") && s.shape.size() >= 2 ? 1.0 / std::sqrt(fan) : 0.5;
    std::uniform_real_distribution<double> d(-bound, bound);
    for (auto& x : v) x = float(norm_gain ? 1.0 + 0.2 * d(rng) / bound : d(rng));
    w.tensors[s.key] = Array::f32(s.shape, v);
  }
  // Multiplies the all-zero query input, so inference ignores it, but checkpoints carry it.
  const int64_t D = c.dec.dim;
  w.tensors["mano_head.transformer.to_token_embedding.weight"] =
      Array::f32({D, 1}, std::vector<float>(size_t(D), 0.5f));
  return w;
}

}  // namespace haptic
