#include "host/run_options.h"

#include "host/backend_choice.h"
#include "host/cli_checks.h"
#include "host/file_hash.h"
#include "host/precision_choice.h"
#include "model/mano/mano_model.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <future>

namespace haptic {

const char* const kRunFooter =
    "Boxes and gaps: a track needs its own box in at least half of the video's frames "
    "(--min-track-frames), else it is skipped with a warning. Frames without a box get one filled in: linear interpolation of centre "
    "and size between the nearest boxes before and after, the nearest box before the first or after "
    "the last. Then (--box-smoothing official) centres and sizes are smoothed as the official demo "
    "does. Filled-in frames are marked `interpolated` in <track>.npz/.json and drawn grey in "
    "overlay.mp4. Boxes smaller than 32 px get a warning (the network's crops are 256 px).";

void add_camera_motion_option(CLI::App& c, CameraCli& o, const std::string& lead) {
  c.add_option("--camera-motion", o.motion,
               lead + "none (default: the camera is taken as still, world = camera) or estimate (its "
               "rotation from the video's background, hands masked; translation stays zero; per-frame "
               "inlier counts in summary.json camera.support)")
      ->check(camera_motion_check());
}

void add_run_options(CLI::App& c, RunCli& o, bool inputs) {
  if (inputs) {
    c.add_option("--video", o.video, "video file (mp4, avi, mkv, ...) or folder of images (sorted by name)")->required();
    c.add_option("--boxes", o.boxes, "hand boxes: JSON {\"tracks\": [{\"id\", \"side\", \"boxes\"}], \"intrinsics\"?} "
                                     "or CSV frame,track,side,x1,y1,x2,y2 (default: the hands are detected "
                                     "first with MediaPipe Hands, and the boxes and keypoints kept in "
                                     "OUT/inputs/ for `haptic refine`)");
    detect::add_detect_options(c, o.detector, "--detector-model");
    c.add_option("--weights", o.weights, "weights (.safetensors from `haptic convert`)")->required();
    c.add_option("--out", o.out, "output folder; made whole at the end (a non-empty folder that holds no "
                                 "earlier run is refused unless --force)")
        ->required();
    c.add_option("--camera-poses", o.camera.poses,
                 "the camera's pose per frame, the world frame of world_* outputs, in metres (default: none, "
                 "the identity: world = camera): TUM RGB-D text `t tx ty tz qx qy qz qw` (camera in the world), "
                 "COLMAP images.txt (world -> camera; NAME matched to the folder's image names, or by the "
                 "number in it, 1-based as ffmpeg writes frames), or JSON [4x4 world -> camera per frame, "
                 "null for a gap]; gaps are filled (slerp + linear) and marked in summary.json");
    c.add_option("--camera-poses-format", o.camera.format,
                 "auto (default: .json -> json, images.txt or a COLMAP header -> colmap, else tum), tum, colmap, json")
        ->check(pose_format_check());
    c.add_option("--camera-poses-match", o.camera.match,
                 "TUM lines to frames: index (default: one line per frame, in order) or time (frame f at "
                 "t0 + f/fps, t0 from --camera-poses-t0 or the first timestamp; the nearest pose within "
                 "half a frame, other frames are gaps)")
        ->check(pose_match_check());
    c.add_option("--camera-poses-t0", o.camera.t0,
                 "with --camera-poses-match time: the TUM timestamp of the video's first frame (default: "
                 "the file's first timestamp; 0 when the times count from the video's start)")
        ->check(pose_t0_check());
    c.add_option("--camera-poses-scale", o.camera.scale,
                 "metres per unit of the pose file's translations (default 1: the file is in metres; a "
                 "COLMAP model's scale is arbitrary)")
        ->check(pose_scale_check());
    add_camera_motion_option(c, o.camera, "without --camera-poses: ");
    c.get_option("--camera-motion")->excludes("--camera-poses");
    c.add_flag("--force", o.force, "replace a non-empty --out that holds no earlier run's outputs (default: refuse)");
  }
  c.add_option("--mano", o.mano, "hand model: MANO_RIGHT.pkl, or safetensors/npz with mano.* "
                                  "(default: the weights' own mano.* tensors)");
  c.add_option("--backend", o.backend, kBackendHelp)->check(CLI::IsMember({"auto", "vulkan", "cpu"}));
  c.add_option("--device", o.device, "Vulkan device index (default: the best by type; see `haptic devices`)");
  c.add_option("--uplift", o.uplift, "haptic (depth chaining, default) or weak2full")
      ->check(CLI::IsMember({"haptic", "weak2full"}));
  c.add_option("--fx", o.fx, "focal length in pixels (default: the boxes file's, else sqrt(W^2+H^2))")
      ->check(finite_number(true, "a focal length in pixels"));
  c.add_option("--fy", o.fy, "kept in the outputs; the formulas use fx for both axes (default: fx)")
      ->check(finite_number(true, "a focal length in pixels"));
  c.add_option("--cx", o.cx, "principal point x in pixels (default: the boxes file's, else W/2)")
      ->check(finite_number(false, "a number of pixels"));
  c.add_option("--cy", o.cy, "principal point y in pixels (default: the boxes file's, else H/2)")
      ->check(finite_number(false, "a number of pixels"));
  c.add_option("--box-scale", o.box_scale, "crop side factor: the crop's side is 3x the box's longer side times K (default 1: "
                                            "the official crop for tight boxes, as the built-in tracker's, which "
                                            "box the hand's 21 landmarks; below 1 for loose boxes)")
      ->check(finite_number(true, "a crop side factor"));
  c.add_option("--min-track-frames", o.min_track_frames,
               "the fraction of the video's frames a track needs its own box in, else it is skipped "
               "(default 0.5; lower it for hands the tracker finds only now and then: the rest are filled in)")
      ->check(fraction_check("a fraction of the frames"));
  c.add_option("--box-smoothing", o.smoothing, "official (default: the demo's AdamW smoothing) or none")
      ->check(CLI::IsMember({"official", "none"}));
  c.add_option("--window", o.window, "frames per network window T (default: the weights' own, 8; at least 2 "
                                     "with --uplift haptic, whose depth chain links windows; 1 with weak2full)")
      ->check(whole_number(1, 1 << 20, "frames per window, 2..the model's frame table (30 for HaPTIC)", "FRAMES"));
  c.add_option("--video-size", o.video_size, "longest side of overlay.mp4 in pixels (default 1280; 0: the "
                                              "video's own size, much slower at 4K)")
      ->check(video_size_check());
  c.add_flag("--skip-bad-images", o.skip_bad_images, "an image of a --video folder that does not decode (or a JPEG "
                                                      "cut short) becomes an invalid frame instead of an error "
                                                      "(default: stop, naming the file)");
  add_precision_options(c, o.precision);
  c.add_flag("--no-videos", o.no_videos, "skip overlay.mp4, <track>_side.mp4 and <track>_world_side.mp4 (default: write them)");
  c.add_flag("-q,--quiet", o.quiet, "no progress or notes on stderr (default: progress for every stage)");
  c.footer(kRunFooter);
}

RunOptions to_run_options(const RunCli& o) {
  RunOptions r;
  r.video = o.video;
  r.boxes = o.boxes;
  r.out = o.out;
  r.uplift = o.uplift == "weak2full" ? Uplift::Weak2Full : Uplift::Haptic;
  r.intrinsics = {o.fx, o.fy, o.cx, o.cy};
  check_intrinsics_flags(r.intrinsics, "--");
  if (!(std::isfinite(o.box_scale) && o.box_scale > 0))
    throw InputError("--box-scale " + std::to_string(o.box_scale) + ": expected a finite crop side factor > 0");
  r.box_scale = o.box_scale;
  if (!(o.min_track_frames > 0 && o.min_track_frames <= 1))
    throw InputError("--min-track-frames " + std::to_string(o.min_track_frames) +
                     ": expected a fraction of the frames in (0, 1]");
  r.min_track_frames = o.min_track_frames;
  r.smoothing = o.smoothing == "none" ? BoxSmoothing::None : BoxSmoothing::Official;
  r.window_given = o.window.has_value();
  r.window = o.window.value_or(0);
  if (r.window_given && r.window < 2 && r.uplift == Uplift::Haptic)
    throw InputError("--window " + std::to_string(r.window) + ": the haptic uplift chains depth from one window "
                     "to the next through their shared frame, so it needs T >= 2 (--uplift weak2full allows 1)");
  if (r.window_given && r.window < 1)
    throw InputError("--window " + std::to_string(r.window) + ": expected at least 1 frame per window");
  r.quiet = o.quiet;
  r.videos = !o.no_videos;
  r.video_size = o.video_size;
  r.skip_bad_images = o.skip_bad_images;
  r.force = o.force;
  r.camera = to_camera_input(o.camera);
  return r;
}

void resolve_run_backend(RunCli& o) {
  if (o.backend == "auto" || o.backend_why.empty()) {
    const BackendChoice c = resolve_backend(o.backend, o.device, o.quiet);
    o.backend_why = c.why;
  }
  check_precision_backend(o.precision, o.backend);
}

LoadedModel load_model(RunCli& o) {
  resolve_run_backend(o);
  LoadedModel m;
  // The hash reads the file byte by byte (3 s for ViT-H): beside the load, not after it.
  std::future<std::string> hash = std::async(std::launch::async, file_hash_fnv1a64, o.weights);
  const Weights weights = load_weights(o.weights);
  if (!o.mano.empty()) {
    m.mano = load_mano(o.mano);
  } else if (auto own = mano_from_weights(weights)) {
    m.mano = std::move(*own);
  } else {
    throw InputError(o.weights + ": no hand model: the weights carry no mano.* tensors; pass "
                     "--mano MANO_RIGHT.pkl (from the MANO website) or convert the checkpoint "
                     "with `haptic convert --mano`");
  }
  NetworkOptions no;
  no.backend = parse_backend(o.backend);
  if (o.device >= 0) no.device.device_index = uint32_t(o.device);
  if (o.precision == "auto" || o.precision_why.empty())
    o.precision_why = resolve_precision(o.precision, o.backend, weights.config, o.quiet).why;
  no.precision = parse_precision(o.precision);
  m.net = make_network(weights, no, &m.mano);
  m.weights_hash = hash.get();
  return m;
}

}  // namespace haptic
