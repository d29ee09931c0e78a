#include "host/detect/detect_inputs.h"

#include "model/io/array.h"

#include <filesystem>

namespace haptic::detect {

void add_detect_options(CLI::App& c, DetectCli& o, const char* model_flag) {
  c.add_option("--max-hands", o.max_hands, "hands tracked at most (default 2; a third hand at once is written as right_1 or "
                                        "left_1, and so on)")->check(CLI::Range(1, 16));
  c.add_option(model_flag, o.model, "MediaPipe Hands models: full (default) or lite")
      ->check(CLI::IsMember({"full", "lite"}));
  c.add_option("--palm-batch", o.palm_batch,
               "frames whose palm detection runs in one call while it runs every frame (default: 8 "
               "on a GPU, 1 on the CPU path and CPU Vulkan devices, where batching gains nothing)")
      ->check(CLI::Range(1, 64));
  c.add_option("--detector-models", o.models_dir,
               "folder of the MediaPipe .tflite files (default: $HAPTIC_MODELS, else "
               "~/.cache/haptic-vk/models; `haptic models fetch` fills it)");
}

std::unique_ptr<HandModels> make_detector(const DetectCli& o, const std::string& backend, int device) {
  HandModelsOptions mo;
  mo.backend = backend == "vulkan" ? GraphBackend::Vulkan : GraphBackend::Cpu;
  mo.model = o.model;
  mo.models_dir = o.models_dir;
  mo.landmark_batch = o.max_hands;
  if (device >= 0) mo.device.device_index = uint32_t(device);
  return make_hand_models(mo);
}

void require_hands(const DetectResult& r, const std::string& video) {
  if (r.sides.empty())
    throw InputError(video + ": the hand tracker found no hand in any of its " + std::to_string(r.frames) +
                     " frames (give hand boxes with --boxes)");
}

InputDetector::InputDetector(const DetectCli& o, const std::string& backend, int device)
    : opts_(o), models_(make_detector(o, backend, device)), device_(models_->device_name()) {}

DetectedInputs InputDetector::detect(const std::string& video, const std::string& dir, bool quiet) {
  DetectOptions d;
  d.tracker.max_hands = opts_.max_hands;
  d.palm_batch = opts_.palm_batch;
  d.video = false;
  d.quiet = quiet;
  DetectResult r;
  {
    std::lock_guard<std::mutex> lock(mu_);
    r = detect_video(video, dir, *models_, d);
  }
  require_hands(r, video);
  namespace fs = std::filesystem;
  DetectedInputs out;
  out.boxes = (fs::path(dir) / "boxes.json").string();
  out.keypoints = (fs::path(dir) / "keypoints.json").string();
  nlohmann::json tracks = nlohmann::json::array();
  for (const SideTrack& t : r.sides) {
    int64_t n = 0;
    for (const auto& b : t.boxes) n += b.has_value();
    tracks.push_back({{"id", t.id}, {"frames_with_hand", n}});
  }
  out.summary = {{"models", "mediapipe hands " + opts_.model},
                 {"max_hands", opts_.max_hands},
                 {"device", device_},
                 {"frames", r.frames},
                 {"palm_detection_frames", r.palm_frames},
                 {"ms_per_frame", r.frames ? r.track_ms / double(r.frames) : 0.0},
                 {"tracks", tracks}};
  return out;
}

}  // namespace haptic::detect
