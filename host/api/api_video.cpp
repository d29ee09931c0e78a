#include "api_video.h"

namespace haptic_vk::detail {

VideoOpener file_opener(const std::string& path) {
  return [path](bool skip) { return std::make_unique<haptic::VideoSource>(path, skip); };
}

VideoOpener frames_opener(const Frames& f) {
  if (!f.rgb && f.count > 0) throw InputError(std::string(kFramesName) + ": no data");
  haptic::FrameArray a;
  a.rgb = f.rgb;
  a.count = f.count;
  a.width = f.width;
  a.height = f.height;
  a.fps = f.fps;
  a.name = kFramesName;
  haptic::VideoSource check(a);  // the size and rate checked before anything is loaded
  return [a](bool) { return std::make_unique<haptic::VideoSource>(a); };
}

haptic::detect::DetectCli detector_cli(const DetectOptions& o) {
  if (o.model != "full" && o.model != "lite")
    throw InputError("--detector-model " + o.model + ": expected full or lite");
  if (o.max_hands < 1 || o.max_hands > 16)
    throw InputError("--max-hands " + std::to_string(o.max_hands) + ": expected 1..16");
  if (o.palm_batch < 0 || o.palm_batch > 64)
    throw InputError("--palm-batch " + std::to_string(o.palm_batch) + ": expected 1..64 (0: the device's choice)");
  haptic::detect::DetectCli c;
  c.model = o.model;
  c.models_dir = o.models_dir;
  c.max_hands = o.max_hands;
  c.palm_batch = o.palm_batch;
  return c;
}

haptic::detect::DetectResult track_frames(const VideoOpener& open, const haptic::detect::DetectCli& cli,
                                          const ProgressFn& progress, haptic::detect::HandModels& models) {
  haptic::detect::DetectOptions d;
  d.tracker.max_hands = cli.max_hands;
  d.palm_batch = cli.palm_batch;
  d.video = false;
  d.quiet = true;
  std::unique_ptr<haptic::VideoSource> src = open(false);
  std::function<void(int64_t, int64_t)> on;
  if (progress) on = [&](int64_t done, int64_t total) { progress("detect", done, total); };
  return haptic::detect::track_video(*src, models, d, on);
}

}  // namespace haptic_vk::detail
