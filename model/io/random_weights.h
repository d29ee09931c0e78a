#pragma once
// Random weights for any configuration, named as the official state_dict, scaled so activations
// stay of order one through every layer (Linear and conv weights ~ U(±1/√fan_in), norm gains
// near 1). For tests, benchmarks and the demo: a real model's numbers come from a checkpoint.
#include "model/io/weights.h"

#include <cstdint>

namespace haptic {

Weights random_weights(const ModelConfig& c, uint64_t seed);

}  // namespace haptic
