#pragma once
// The embedded demo's inputs, made from nothing: the synthetic hand model, a short video of a
// right and a left synthetic hand moving along known 3D paths in front of a textured wall, the
// tight boxes of the rendered hands, their true camera-space joints, and a small random-weight
// network. Deterministic from a seed.
#include "model/io/weights.h"
#include "model/mano/mano_model.h"

#include <string>

namespace haptic {

struct DemoScene {
  std::string video;    // demo_input.mp4
  std::string boxes;    // demo_boxes.json
  std::string weights;  // demo_weights.safetensors (random network + synthetic hand, mano.*)
  std::string truth;    // folder of <track>.npz with the true joints (for `haptic eval`)
  int frames = 0;
};

// The demo network: the tiny configuration with random weights whose readout is shrunk, so
// its predictions stay near the init buffers (an upright open hand filling its box): the
// pipeline around it is real, the estimates are not.
Weights demo_weights(const ManoModel& hand, uint64_t seed);

DemoScene make_demo_scene(const std::string& dir, uint64_t seed, int frames);

}  // namespace haptic
