#pragma once
// Where the MediaPipe Hands models (Apache-2.0, never in the repository) are found, and the check
// that a file there is the exact published one. tools/fetch_models.sh fills the same folder.
//
// The folder, first that applies:
//   1. override_dir (the command line's --detector-models DIR), when not empty;
//   2. $HAPTIC_MODELS, when set and not empty;
//   3. $XDG_CACHE_HOME/haptic-vk/models, else $HOME/.cache/haptic-vk/models.
#include <cstdint>
#include <span>
#include <string>

namespace haptic {

struct DetectorModelFile {
  const char* name;    // file name in the folder, e.g. "palm_detection_full.tflite"
  uint64_t bytes;      // exact size
  const char* sha256;  // lowercase hex, as sha256sum prints it
};

// The four files of @mediapipe/hands@0.4.1675469240 (the same table as tools/fetch_models.sh).
std::span<const DetectorModelFile> detector_model_files();

// The folder the rules above pick (it need not exist). Throws InputError when none applies
// (no override, no HAPTIC_MODELS, neither XDG_CACHE_HOME nor HOME set).
std::string detector_models_dir(const std::string& override_dir = "");

// The full path of model `name` (a file name of detector_model_files(), with or without the
// ".tflite"), after checking that the file exists with the right size and SHA-256. Throws
// InputError naming the file, what is wrong with it, and the command that fetches it
// (tools/fetch_models.sh [DIR]); std::invalid_argument for a name that is not one of the four.
std::string detector_model_path(const std::string& name, const std::string& override_dir = "");

}  // namespace haptic
