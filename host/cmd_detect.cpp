// `haptic detect`: hands found, tracked and keypointed on a video with MediaPipe Hands (the
// palm detector and the landmark model, run by the engine), written as the boxes `haptic run`
// reads and the keypoints `haptic refine` fits (host/detect/).
//
// The models come from the TFLite graph executor (model/detector/); until that lands the
// command is not built, so the program builds without it.
#if __has_include("model/detector/hand_models_graph.h")
#include "host/command.h"
#include "host/detect/detect_video.h"
#include "model/detector/hand_models_graph.h"
#include "model/io/array.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

namespace haptic {
namespace {

const char* kFooter = R"(Outputs in --out:
  boxes.json      the `haptic run --boxes` format: one track per hand side ("right", "left"),
                  a box (the min/max of the hand's 21 landmarks, pixels) or null per frame;
  keypoints.json  the `haptic refine --keypoints` format: per track and frame the 21 landmarks
                  [x, y, confidence] in pixels (confidence: the hand's presence score), or null;
  detect.mp4      the video with boxes, skeletons, track ids and sides (not with --no-videos).
Tracking follows MediaPipe Hands on video: palm detection only while fewer than --max-hands
hands are tracked, landmarks on every tracked region. A hand lost for up to 15 frames and found
again within one hand size keeps its track id. Sides come from the landmark model's handedness,
voted over each track's frames; two tracks in one frame never share a side (the more confident
keeps it). The models: palm_detection_<model>.tflite and hand_landmark_<model>.tflite in
--detector-models, else $HAPTIC_MODELS, else ~/.cache/haptic-vk/models (tools/fetch_models.sh).
)";

std::string models_dir(const std::string& given) {
  if (!given.empty()) return given;
  if (const char* env = std::getenv("HAPTIC_MODELS"); env && *env) return env;
  const char* home = std::getenv("HOME");
  return (std::filesystem::path(home ? home : ".") / ".cache" / "haptic-vk" / "models").string();
}

struct Opts {
  std::string video, out, backend = "auto", model = "full", models;
  int max_hands = 2;
  bool no_videos = false, quiet = false;
};

void run_detect(const Opts& o) {
  if (o.max_hands < 1) throw InputError("--max-hands: expected at least 1, got " + std::to_string(o.max_hands));
  auto models = detect::make_hand_models(o.backend, o.model, models_dir(o.models));
  detect::DetectOptions opt;
  opt.tracker.max_hands = o.max_hands;
  opt.video = !o.no_videos;
  opt.quiet = o.quiet;
  const detect::DetectResult r = detect::detect_video(o.video, o.out, *models, opt);
  std::printf("%lld frames, palm detection on %lld, %lld hands found in %d tracks, %.1f ms/frame\n",
              (long long)r.frames, (long long)r.palm_frames, (long long)r.hand_frames, r.tracks,
              r.track_ms / double(r.frames));
  for (const detect::SideTrack& t : r.sides) {
    int n = 0;
    for (const auto& b : t.boxes) n += b.has_value();
    std::printf("  %-5s %d of %lld frames\n", t.id.c_str(), n, (long long)r.frames);
  }
  if (r.sides.empty()) std::printf("  no hands found\n");
}

const Command kDetect("detect", [](CLI::App& app) {
  auto* c = app.add_subcommand("detect", "Find, track and keypoint hands in a video (boxes for `run`, keypoints for `refine`)");
  c->footer(kFooter);
  auto o = std::make_shared<Opts>();
  c->add_option("--video", o->video, "video file or folder of images")->required();
  c->add_option("--out", o->out, "output folder")->required();
  c->add_option("--backend", o->backend, "auto, vulkan or cpu")
      ->check(CLI::IsMember({"auto", "vulkan", "cpu"}))
      ->capture_default_str();
  c->add_option("--max-hands", o->max_hands, "hands tracked at most")->capture_default_str();
  c->add_option("--model", o->model, "full or lite MediaPipe models")
      ->check(CLI::IsMember({"full", "lite"}))
      ->capture_default_str();
  c->add_flag("--no-videos", o->no_videos, "do not write detect.mp4");
  c->add_option("--detector-models", o->models, "folder with the four .tflite files");
  c->add_flag("--quiet", o->quiet, "no progress line");
  c->callback([o] { run_detect(*o); });
});

}  // namespace
}  // namespace haptic
#endif
