#pragma once
// The options `haptic run`, `haptic demo` and `haptic batch` share, and loading the model they
// name.
#include "host/camera/camera_options.h"
#include "host/detect/detect_inputs.h"
#include "host/run_pipeline.h"

#include <CLI/CLI.hpp>

#include <memory>
#include <optional>
#include <string>

namespace haptic {

struct RunCli {
  std::string video, boxes, weights, mano, out;
  std::string backend = "auto", uplift = "haptic", smoothing = "official";
  std::string backend_why;  // set by resolve_backend (host/backend_choice.h)
  // --precision (and --f16): f32, f16, bf16 or auto; load_model replaces auto by the choice and
  // sets precision_why (host/precision_choice.h).
  std::string precision = "f32", precision_why;
  std::optional<float> fx, fy, cx, cy;
  float box_scale = 1.f;
  double min_track_frames = kMinTrackFrames;  // --min-track-frames
  std::optional<int> window;
  int device = -1;
  int video_size = 1280;
  bool quiet = false, no_videos = false, force = false, skip_bad_images = false;
  detect::DetectCli detector;  // without --boxes: the hand tracker's options
  // --camera-poses* and --camera-motion (run; batch has --camera-motion and the manifest's
  // camera fields): the world frame of the outputs.
  CameraCli camera;
};

// The gap rule and the defaults, for --help (README "Boxes, gaps and defaults" says the same).
extern const char* const kRunFooter;

// Adds the options to `c`; `inputs` adds --video, --boxes, --weights and --out (run), which
// the demo makes itself. Every option's help states its default.
void add_run_options(CLI::App& c, RunCli& o, bool inputs);

// --camera-motion none|estimate into o.motion (run: with the pose options; batch: the default of
// the manifest's entries); `lead` starts its help.
void add_camera_motion_option(CLI::App& c, CameraCli& o, const std::string& lead);

// The command-line values checked (InputError naming the option: a non-finite or
// non-positive focal length, a non-finite principal point, ...) and turned into options.
RunOptions to_run_options(const RunCli& o);

// Replaces o.backend "auto" by the choice for this machine and says why on stderr (unless
// quiet), and refuses a --precision that backend does not implement; call before anything
// touches Vulkan. load_model calls it too.
void resolve_run_backend(RunCli& o);

// The file's weights are not kept: the network holds its own copy (float32 on the CPU path, the
// device's on Vulkan), and keeping the file's too would double the resident memory of a run
// (2.5 GB more for ViT-H).
struct LoadedModel {
  std::string weights_hash;  // FNV-1a 64 of the weight file, hex (provenance, batch resume)
  ManoModel mano;
  std::unique_ptr<Network> net;
};

// Loads the weights and the hand model (--mano, else the weights' mano.* tensors; neither is
// an error telling the user where to get one) and builds the network on the chosen backend.
LoadedModel load_model(RunCli& o);

}  // namespace haptic
