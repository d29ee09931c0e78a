#include "host/run_options.h"

#include "host/file_hash.h"
#include "model/mano/mano_model.h"

#include <future>

namespace haptic {

void add_run_options(CLI::App& c, RunCli& o, bool inputs) {
  if (inputs) {
    c.add_option("--video", o.video, "video file (mp4, avi, mkv, ...) or folder of images")->required();
    c.add_option("--boxes", o.boxes, "hand boxes: JSON {\"tracks\": [...]} or CSV frame,track,side,x1,y1,x2,y2")
        ->required();
    c.add_option("--weights", o.weights, "weights (.safetensors from `haptic convert`)")->required();
    c.add_option("--out", o.out, "output folder")->required();
  }
  c.add_option("--mano", o.mano, "hand model: MANO_RIGHT.pkl, or safetensors/npz with mano.* "
                                  "(default: the weights' own mano.* tensors)");
  c.add_option("--backend", o.backend, "vulkan or cpu")->check(CLI::IsMember({"vulkan", "cpu"}));
  c.add_option("--device", o.device, "Vulkan device index (see `haptic devices`)");
  c.add_option("--uplift", o.uplift, "haptic (depth chaining, default) or weak2full")
      ->check(CLI::IsMember({"haptic", "weak2full"}));
  c.add_option("--fx", o.fx, "focal length in pixels (default: boxes file, else sqrt(W^2+H^2))");
  c.add_option("--fy", o.fy, "kept in the outputs; the formulas use fx for both axes");
  c.add_option("--cx", o.cx, "principal point x (default W/2)");
  c.add_option("--cy", o.cy, "principal point y (default H/2)");
  c.add_option("--box-scale", o.box_scale, "crop side factor (1 for tight boxes; ~0.67 for detector boxes)")
      ->check(CLI::PositiveNumber);
  c.add_option("--box-smoothing", o.smoothing, "official (the demo's AdamW smoothing) or none")
      ->check(CLI::IsMember({"official", "none"}));
  c.add_option("--window", o.window, "frames per window T (default: the weights' own, 8)");
  c.add_flag("--f16", o.f16, "round float32 weights to fp16 on the device (halves device memory)");
  c.add_flag("--no-videos", o.no_videos, "skip overlay.mp4 and <track>_side.mp4");
  c.add_flag("-q,--quiet", o.quiet, "no progress on stderr");
}

RunOptions to_run_options(const RunCli& o) {
  RunOptions r;
  r.video = o.video;
  r.boxes = o.boxes;
  r.out = o.out;
  r.uplift = o.uplift == "weak2full" ? Uplift::Weak2Full : Uplift::Haptic;
  r.intrinsics = {o.fx, o.fy, o.cx, o.cy};
  r.box_scale = o.box_scale;
  r.smoothing = o.smoothing == "none" ? BoxSmoothing::None : BoxSmoothing::Official;
  r.window = o.window;
  r.quiet = o.quiet;
  r.videos = !o.no_videos;
  return r;
}

LoadedModel load_model(const RunCli& o) {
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
  no.f16_weights = o.f16;
  m.net = make_network(weights, no, &m.mano);
  m.weights_hash = hash.get();
  return m;
}

}  // namespace haptic
