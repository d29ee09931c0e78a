#pragma once
// The hand tracker as the first stage of `haptic run`, `haptic batch` and the options they
// share with `haptic detect`: when no boxes file is given, the video's hands are detected and
// DIR/boxes.json (for the network) and DIR/keypoints.json (for `haptic refine`) written.
#include "host/detect/detect_video.h"
#include "model/detector/hand_models_graph.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <memory>
#include <mutex>
#include <string>

namespace haptic::detect {

struct DetectCli {
  std::string model = "full";  // MediaPipe model size: full or lite
  std::string models_dir;      // --detector-models
  int max_hands = 2;
  int palm_batch = 0;          // frames per palm call (0: 8 on a GPU, 1 elsewhere)
};

// --max-hands, --detector-models and the model size (`model_flag`: "--model" for detect,
// "--detector-model" where --model would be ambiguous).
void add_detect_options(CLI::App& c, DetectCli& o, const char* model_flag);

// The hand models on the backend already chosen for the command ("vulkan" or "cpu"); `device`
// >= 0: that Vulkan device.
std::unique_ptr<HandModels> make_detector(const DetectCli& o, const std::string& backend, int device);

struct DetectedInputs {
  std::string boxes, keypoints;  // the files written
  nlohmann::json summary;        // for summary.json: models, device, frames, timing
};

// The InputError `haptic run` gives when the tracker found no hand in `video`.
void require_hands(const DetectResult& r, const std::string& video);

// Runs the tracker over `video` into `dir` (no detect.mp4). A video in which no hand is found
// is an InputError naming it. `models` may be shared by several threads: calls are serialised.
class InputDetector {
 public:
  InputDetector(const DetectCli& o, const std::string& backend, int device);
  DetectedInputs detect(const std::string& video, const std::string& dir, bool quiet);

 private:
  DetectCli opts_;
  std::unique_ptr<HandModels> models_;
  std::string device_;
  std::mutex mu_;
};

}  // namespace haptic::detect
