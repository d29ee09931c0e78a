#pragma once
// Random weights for any configuration, named as the official state_dict, scaled so activations
// stay of order one through every layer (Linear and conv weights ~ U(±1/√fan_in), norm gains
// near 1). For tests, benchmarks and the demo: a real model's numbers come from a checkpoint.
#include "model/io/weights.h"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace haptic {

Weights random_weights(const ModelConfig& c, uint64_t seed);

// n floats uniform in [lo, hi) from a 64-bit Mersenne Twister: the one source of the tests',
// the bench's and the device self-check's random inputs (the same seed, the same numbers).
std::vector<float> uniform_floats(size_t n, uint64_t seed, float lo = -1.f, float hi = 1.f);

}  // namespace haptic
