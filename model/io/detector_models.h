#pragma once
// Where the MediaPipe Hands models (Apache-2.0, never in the repository) are found, and the check
// that a file there is the exact published one. `haptic models fetch` fills the same folder.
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
  // Where it is in the npm package's tarball: the member `package_file`, whole (end == 0), or
  // its bytes [begin, end) (the palm models are not package files: they sit inside the packed
  // asset file, at the offsets of the package's hands_solution_packed_assets_loader.js).
  const char* package_file;
  uint64_t begin, end;
};

// The npm package that holds the four models, pinned to one version and its tarball's hash.
struct DetectorModelsPackage {
  const char* spec;     // what `npm pack` is given
  const char* tarball;  // the file name `npm pack` writes
  const char* sha256;   // of the tarball
};

// The four files of @mediapipe/hands@0.4.1675469240.
std::span<const DetectorModelFile> detector_model_files();
const DetectorModelsPackage& detector_models_package();

// The command that fills the folder the rules below pick for override_dir (what every message
// about a missing or wrong model tells the user to run).
std::string detector_models_fetch_command(const std::string& override_dir = "");

// The state of one model file in a folder: "" when it is there with the right size and SHA-256,
// else what is wrong ("missing", "is 12 bytes, expected ...", ...).
std::string detector_model_problem(const std::string& path, const DetectorModelFile& want);

// The folder the rules above pick (it need not exist). Throws InputError when none applies
// (no override, no HAPTIC_MODELS, neither XDG_CACHE_HOME nor HOME set).
std::string detector_models_dir(const std::string& override_dir = "");

// The full path of model `name` (a file name of detector_model_files(), with or without the
// ".tflite"), after checking that the file exists with the right size and SHA-256. Throws
// InputError naming the file, what is wrong with it, and the command that fetches it
// (haptic models fetch); std::invalid_argument for a name that is not one of the four.
std::string detector_model_path(const std::string& name, const std::string& override_dir = "");

}  // namespace haptic
