// Writes the synthetic hand model (SPEC §6) as safetensors with `mano.*` tensors, the same
// names as the checkpoint's MANO buffers, so every consumer of a hand model can read it.
#include "model/io/safetensors.h"
#include "model/mano/mano_model.h"
#include "model/mano/synthetic_hand.h"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  CLI::App app{"make_synthetic_mano: the synthetic MANO-structured hand model (not MANO data)"};
  uint64_t seed = 0;
  std::string out;
  app.add_option("--seed", seed, "seed for proportions and the shape / pose bases");
  app.add_option("--out", out, "output .safetensors")->required();
  CLI11_PARSE(app, argc, argv);
  try {
    haptic::ArrayMap arrays = haptic::make_synthetic_hand(seed);
    // Loading it back validates sizes, rows and indices before anything is written.
    haptic::mano_from_arrays(arrays, "mano.", "synthetic hand (seed " + std::to_string(seed) + ")");
    haptic::write_safetensors(out, arrays,
                              {{"format", "pt"},
                               {"content", "synthetic MANO-structured hand model, not MANO data"},
                               {"seed", std::to_string(seed)}});
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_synthetic_mano: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
