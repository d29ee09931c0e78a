// `haptic detect`: hands found, tracked and keypointed on a video with MediaPipe Hands (the
// palm detector and the landmark model, run by the engine), written as the boxes `haptic run`
// reads and the keypoints `haptic refine` fits (host/detect/).
#include "host/command.h"
#include "host/backend_choice.h"
#include "host/cli_checks.h"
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
  boxes.json      the `haptic run --boxes` format: one track per hand side ("right", "left";
                  more hands at once with --max-hands > 2: "right_1", "left_1", "right_2", ...),
                  a box (the min/max of the hand's 21 landmarks, pixels) or null per frame;
  keypoints.json  the `haptic refine --keypoints` format: per track and frame the 21 landmarks
                  [x, y, confidence] in pixels (confidence: the hand's presence score), or null;
  detect.mp4      the video with boxes, skeletons, track ids and output tracks, at --video-size
                  (not with --no-videos).
Tracking follows MediaPipe Hands on video: palm detection only while fewer than --max-hands
hands are tracked, landmarks on every tracked region. A hand lost for up to 15 frames and found
again within one hand size keeps its track id. Sides come from the landmark model's handedness,
each frame weighted by its confidence, presence and palm score, decided early and revised only
on strong contrary evidence (docs/hand_tracking.md); two hands overlapping at IoU > 0.5 are one
hand; two tracks in one frame never share a side (the more confident keeps it), and a third hand at once keeps its side in the next free output track of that side
(right_1, left_1, ...), so every track is written. The models: palm_detection_<model>.tflite and
hand_landmark_<model>.tflite in --detector-models, else $HAPTIC_MODELS, else
~/.cache/haptic-vk/models (`haptic models fetch`).
)";

struct Opts {
  std::string video, out, backend = "auto";
  DetectCli det;
  int device = -1;
  int video_size = 1280;
  bool no_videos = false, quiet = false, force = false;
};

void run_detect(Opts o) {
  // run's folder rules (host/run_folder.h): checked before any model is loaded, written in a
  // staging sibling and swapped in whole, and a folder holding anything but an earlier
  // detection's files (a finished run, say) is refused unless --force.
  RunOutputFolder folder(o.out, o.force, FolderFor::Detect);
  resolve_backend(o.backend, o.device, o.quiet);
  auto models = detect::make_detector(o.det, o.backend, o.device);
  detect::DetectOptions opt;
  opt.tracker.max_hands = o.det.max_hands;
  opt.palm_batch = o.det.palm_batch;
  opt.video = !o.no_videos;
  opt.video_size = o.video_size;
  opt.quiet = o.quiet;
  const detect::DetectResult r = detect::detect_video(o.video, folder.staging(), *models, opt);
  folder.commit();
  const double n = double(r.frames);
  // Per stage, so a long detect.mp4 is not hidden in the tracker's rate.
  std::printf("%lld frames, palm detection on %lld, %lld hands found in %d tracks, %.1f ms/frame on %s "
              "(tracking %.1f ms/frame, writing%s %.1f ms/frame)\n",
              (long long)r.frames, (long long)r.palm_frames, (long long)r.hand_frames, r.tracks,
              (r.track_ms + r.write_ms) / n, models->device_name().c_str(), r.track_ms / n,
              o.no_videos ? "" : " with detect.mp4", r.write_ms / n);
  for (const detect::SideTrack& t : r.sides) {
    int k = 0;
    for (const auto& b : t.boxes) k += b.has_value();
    std::printf("  %-7s %d of %lld frames\n", t.id.c_str(), k, (long long)r.frames);
  }
  if (r.sides.empty()) std::printf("  no hands found\n");
}

const Command kDetect("detect", [](CLI::App& app) {
  auto* c = app.add_subcommand("detect", "Find, track and keypoint hands in a video (boxes for `run`, keypoints for `refine`)");
  c->footer(kFooter);
  auto o = std::make_shared<Opts>();
  c->add_option("--video", o->video, "video file or folder of images")->required();
  c->add_option("--out", o->out, "output folder; made whole at the end (a non-empty folder holding other files "
                                 "than an earlier detection's is refused unless --force)")
      ->required();
  c->add_option("--backend", o->backend, kBackendHelp)->check(CLI::IsMember({"auto", "vulkan", "cpu"}));
  c->add_option("--device", o->device, "Vulkan device index (default: the best by type; see `haptic devices`)");
  detect::add_detect_options(*c, o->det, "--model");
  c->add_flag("--no-videos", o->no_videos, "do not write detect.mp4 (default: write it)");
  c->add_option("--video-size", o->video_size, "longest side of detect.mp4 in pixels (default 1280; 0: the "
                                               "video's own size, much slower at 4K)")
      ->check(video_size_check());
  c->add_flag("--force", o->force, "replace a non-empty --out that holds other files than an earlier "
                                   "detection's (default: refuse)");
  c->add_flag("-q,--quiet", o->quiet, "no progress lines (tracking, writing detect.mp4)");
  c->callback([o] { run_detect(*o); });
});

}  // namespace
}  // namespace haptic
