#pragma once
// The options `haptic run`, `haptic demo` and `haptic batch` share, and loading the model they
// name.
#include "host/run_pipeline.h"

#include <CLI/CLI.hpp>

#include <memory>
#include <optional>
#include <string>

namespace haptic {

struct RunCli {
  std::string video, boxes, weights, mano, out;
  std::string backend = "vulkan", uplift = "haptic", smoothing = "official";
  std::optional<float> fx, fy, cx, cy;
  float box_scale = 1.f;
  int window = 0;
  int device = -1;
  bool quiet = false, no_videos = false, f16 = false;
};

// Adds the options to `c`; `inputs` adds --video, --boxes and --out (run), which the demo
// makes itself.
void add_run_options(CLI::App& c, RunCli& o, bool inputs);

RunOptions to_run_options(const RunCli& o);

// The file's weights are not kept: the network holds its own copy (float32 on the CPU path, the
// device's on Vulkan), and keeping the file's too would double the resident memory of a run
// (2.5 GB more for ViT-H).
struct LoadedModel {
  std::string weights_hash;  // FNV-1a 64 of the weight file, hex (provenance, batch resume)
  ManoModel mano;
  std::unique_ptr<Network> net;
};

// Loads the weights and the hand model (--mano, else the weights' mano.* tensors; neither is
// an error telling the user where to get one) and builds the network on the chosen backend.
LoadedModel load_model(const RunCli& o);

}  // namespace haptic
