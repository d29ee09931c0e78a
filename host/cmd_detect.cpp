// `haptic detect`: hands found, tracked and keypointed on a video with MediaPipe Hands (the
// palm detector and the landmark model, run by the engine), written as the boxes `haptic run`
// reads and the keypoints `haptic refine` fits (host/detect/).
#include "host/command.h"
#include "host/backend_choice.h"
#include "host/detect/detect_inputs.h"
#include "host/run_folder.h"
#include "model/io/array.h"

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

namespace haptic {
namespace {

using detect::DetectCli;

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
--detector-models, else $HAPTIC_MODELS, else ~/.cache/haptic-vk/models (`haptic models fetch`).
)";

struct Opts {
  std::string video, out, backend = "auto";
  DetectCli det;
  int device = -1;
  bool no_videos = false, quiet = false;
};

// Before any model is loaded or frame decoded: --out must be a folder we can write in, or one
// we can make (its nearest existing ancestor is probed, so nothing is created yet).
void check_out(const std::string& out) {
  namespace fs = std::filesystem;
  if (out.empty()) throw InputError("--out: expected a folder, got an empty path");
  std::error_code ec;
  if (fs::exists(out, ec) && !fs::is_directory(out, ec))
    throw InputError("--out " + out + ": exists and is not a folder");
  fs::path dir = fs::absolute(out, ec);
  while (!dir.empty() && !fs::exists(dir, ec) && dir != dir.parent_path()) dir = dir.parent_path();
  if (!fs::is_directory(dir, ec)) throw InputError("--out " + out + ": " + dir.string() + " is not a folder");
  probe_writable_folder(dir.string(), "--out " + out);
}

void run_detect(Opts o) {
  check_out(o.out);
  resolve_backend(o.backend, o.device, o.quiet);
  auto models = detect::make_detector(o.det, o.backend, o.device);
  detect::DetectOptions opt;
  opt.tracker.max_hands = o.det.max_hands;
  opt.palm_batch = o.det.palm_batch;
  opt.video = !o.no_videos;
  opt.quiet = o.quiet;
  const detect::DetectResult r = detect::detect_video(o.video, o.out, *models, opt);
  std::printf("%lld frames, palm detection on %lld, %lld hands found in %d tracks, %.1f ms/frame on %s\n",
              (long long)r.frames, (long long)r.palm_frames, (long long)r.hand_frames, r.tracks,
              r.track_ms / double(r.frames), models->device_name().c_str());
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
  c->add_option("--backend", o->backend, kBackendHelp)->check(CLI::IsMember({"auto", "vulkan", "cpu"}));
  c->add_option("--device", o->device, "Vulkan device index (default: the best by type; see `haptic devices`)");
  detect::add_detect_options(*c, o->det, "--model");
  c->add_flag("--no-videos", o->no_videos, "do not write detect.mp4 (default: write it)");
  c->add_flag("-q,--quiet", o->quiet, "no progress line");
  c->callback([o] { run_detect(*o); });
});

}  // namespace
}  // namespace haptic
