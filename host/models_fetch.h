#pragma once
// `haptic models fetch`: the four MediaPipe Hands models from their pinned npm package, through
// the ordinary npm client (so the user's npm settings, registry and proxy included, apply), the
// package's SHA-256 checked before anything is taken from it, each model's after.
#include <functional>
#include <string>
#include <vector>

namespace haptic {

struct ModelsFetched {
  std::string dir;
  std::vector<std::string> fetched;  // file names written now
  std::vector<std::string> kept;     // already there with the right hash
};

// Fills the folder detector_models_dir(override_dir) picks. Idempotent: nothing is downloaded
// when all four are there and right. Atomic per file: a model appears under its name only once
// checked. `say` gets one line per step. Throws InputError (no npm, a folder that cannot be
// written, npm failing, a package or model with the wrong hash), naming what and where.
ModelsFetched fetch_detector_models(const std::string& override_dir,
                                    const std::function<void(const std::string&)>& say);

}  // namespace haptic
