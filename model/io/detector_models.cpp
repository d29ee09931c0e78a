#include "model/io/detector_models.h"

#include "model/io/user_cache.h"

#include "model/io/array.h"
#include "model/io/sha256.h"

#include <array>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <system_error>

namespace fs = std::filesystem;

namespace haptic {

namespace {

constexpr DetectorModelsPackage kPackage{
    "@mediapipe/hands@0.4.1675469240", "mediapipe-hands-0.4.1675469240.tgz",
    "bdd5be939c60cbd72a49f4b6141407683cf2a67263598e1a44757d70b3dfcb8a"};

constexpr const char* kPacked = "package/hands_solution_packed_assets.data";
constexpr std::array<DetectorModelFile, 4> kFiles{{
    {"palm_detection_full.tflite", 2341280,
     "2f25e740121983f68ffc05f99991d524dc0ea812134f6316a26125816941ee85", kPacked, 11, 2341291},
    {"palm_detection_lite.tflite", 1985440,
     "e9a4aaddf90dda56a87235303cf00e4c2d3fb28725f68fd88772997dac905c18", kPacked, 2341291, 4326731},
    {"hand_landmark_full.tflite", 5478688,
     "8c026882c9ec059ce0f8e75266bee5a9a23c341a40e0000df755374d3d1b9b68",
     "package/hand_landmark_full.tflite", 0, 0},
    {"hand_landmark_lite.tflite", 2071408,
     "d7fde8ac11f8ce03f8663775bfc323f4fc9f2a38062b4f4efa142874ef5b2a48",
     "package/hand_landmark_lite.tflite", 0, 0},
}};

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v ? v : "";
}

struct Resolved {
  std::string dir;
  std::string source;     // which rule chose it, for the error message
  std::string fetch_cmd;  // the command that fills exactly this folder
};

Resolved resolve(const std::string& override_dir) {
  if (!override_dir.empty())
    return {override_dir, "--detector-models", "haptic models fetch --detector-models " + override_dir};
  if (std::string e = env("HAPTIC_MODELS"); !e.empty())
    return {e, "HAPTIC_MODELS", "HAPTIC_MODELS=" + e + " haptic models fetch"};
  const std::string cache = user_cache_dir();
  if (cache.empty())
    throw InputError("detector models: no folder to look in (no --detector-models DIR, and "
                     "neither HAPTIC_MODELS, XDG_CACHE_HOME nor HOME is set)");
  return {(fs::path(cache) / "models").string(), "the user's cache", "haptic models fetch"};
}

const DetectorModelFile& find(const std::string& name) {
  for (const DetectorModelFile& f : kFiles)
    if (name == f.name || name + ".tflite" == f.name) return f;
  std::string known;
  for (const DetectorModelFile& f : kFiles) known += std::string(known.empty() ? "" : ", ") + f.name;
  throw std::invalid_argument("detector model '" + name + "' is not one of " + known);
}

}  // namespace

std::span<const DetectorModelFile> detector_model_files() { return kFiles; }
const DetectorModelsPackage& detector_models_package() { return kPackage; }

std::string detector_models_fetch_command(const std::string& override_dir) {
  return resolve(override_dir).fetch_cmd;
}

std::string detector_model_problem(const std::string& path, const DetectorModelFile& want) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return "missing";
  const uintmax_t size = fs::file_size(path, ec);
  if (ec) return "cannot read its size: " + ec.message();
  if (size != want.bytes)
    return "is " + std::to_string(size) + " bytes, expected " + std::to_string(want.bytes);
  const std::string got = sha256_file_hex(path);
  if (got != want.sha256) return "has SHA-256 " + got + ", expected " + want.sha256;
  return "";
}

std::string detector_models_dir(const std::string& override_dir) { return resolve(override_dir).dir; }

std::string detector_model_path(const std::string& name, const std::string& override_dir) {
  const DetectorModelFile& want = find(name);
  const Resolved r = resolve(override_dir);
  const std::string path = (fs::path(r.dir) / want.name).string();
  const std::string fix = " (folder from " + r.source + "); run " + r.fetch_cmd +
                          " to fetch the MediaPipe Hands models";
  const std::string problem = detector_model_problem(path, want);
  if (!problem.empty()) throw InputError(path + ": detector model " + problem + fix);
  return path;
}

}  // namespace haptic
