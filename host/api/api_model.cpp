// haptic_vk::Model: `haptic run` and `haptic forward` on a model loaded once (host/run_options.h
// load_model, host/run_pipeline.h infer_video), with the npz arrays of host/outputs/track_files.h.
#include "api_arrays.h"
#include "api_errors.h"
#include "api_video.h"
#include "haptic_vk/api.h"

#include "host/detect/detect_inputs.h"
#include "host/detect/detect_outputs.h"
#include "host/net_io.h"
#include "host/outputs/track_files.h"
#include "host/run_options.h"
#include "host/run_pipeline.h"
#include "host/video_source.h"

#include <mutex>

namespace haptic_vk {

using detail::file_opener;
using detail::frames_opener;
using detail::kFramesName;
using detail::track_frames;
using detail::VideoOpener;

struct Model::Impl {
  haptic::RunCli cli;  // the options the model was loaded with (backend resolved)
  haptic::LoadedModel m;
  std::mutex mu;       // one call at a time: the network's buffers are reused between calls
};

namespace {

// The options as `haptic run` would read them from its command line, so the checks and their
// messages are the program's.
haptic::RunCli run_cli(const haptic::RunCli& model_cli, const RunOptions& o) {
  haptic::RunCli c = model_cli;
  c.boxes = o.boxes;
  c.fx = o.fx, c.fy = o.fy, c.cx = o.cx, c.cy = o.cy;
  c.window = o.window;
  c.box_scale = o.box_scale;
  c.min_track_frames = o.min_track_frames;
  c.skip_bad_images = o.skip_bad_images;
  c.quiet = true;
  c.no_videos = true;
  if (o.uplift != "haptic" && o.uplift != "weak2full")
    throw InputError("--uplift " + o.uplift + ": expected haptic or weak2full");
  c.uplift = o.uplift;
  if (o.smoothing != "official" && o.smoothing != "none")
    throw InputError("--box-smoothing " + o.smoothing + ": expected official or none");
  c.smoothing = o.smoothing;
  c.detector = detail::detector_cli(o.detector);
  return c;
}

Track to_track(const haptic::TrackResult& t) {
  Track out;
  out.id = t.id;
  out.arrays = detail::to_api(haptic::track_npz_arrays(t, "track '" + t.id + "'"));
  out.strings = haptic::track_npz_strings(t);
  return out;
}

}  // namespace

Model::Model(const ModelOptions& o) : impl_(std::make_unique<Impl>()) {
  detail::guarded([&] {
    haptic::RunCli& c = impl_->cli;
    c.weights = o.weights;
    c.mano = o.mano;
    if (o.backend != "auto" && o.backend != "vulkan" && o.backend != "cpu")
      throw InputError("--backend " + o.backend + ": expected auto, vulkan or cpu");
    c.backend = o.backend;
    c.device = o.device;
    if (o.f16 && o.precision != "f32" && o.precision != "f16")
      throw InputError("f16 and precision '" + o.precision + "': f16 is precision 'f16'; give one of them");
    if (o.precision != "f32" && o.precision != "f16" && o.precision != "bf16" && o.precision != "auto")
      throw InputError("--precision " + o.precision + ": expected f32, f16, bf16 or auto");
    c.precision = o.f16 ? "f16" : o.precision;
    c.quiet = true;
    impl_->m = haptic::load_model(c);
    return 0;
  });
}

Model::~Model() = default;
Model::Model(Model&&) noexcept = default;
Model& Model::operator=(Model&&) noexcept = default;

const std::string& Model::backend() const { return impl_->cli.backend; }
const std::string& Model::precision() const { return impl_->cli.precision; }
const std::string& Model::precision_choice() const { return impl_->cli.precision_why; }
std::string Model::device_name() const { return impl_->m.net->device_name(); }
const std::string& Model::weights_hash() const { return impl_->m.weights_hash; }
int Model::num_frames() const { return impl_->m.net->config().dec.num_frames; }

namespace {

// The shared part of both run()s: `open` gives the video (file or memory) each time it is read.
RunOutput run_model(const haptic::RunCli& model_cli, haptic::LoadedModel& m, const RunOptions& o,
                    const std::string& name, const VideoOpener& open) {
  haptic::RunCli cli = run_cli(model_cli, o);
  cli.video = name;
  haptic::RunOptions opts = haptic::to_run_options(cli);
  RunOutput out;
  if (o.boxes_json) {
    opts.boxes = "boxes";  // what messages call the given JSON
    opts.boxes_text = *o.boxes_json;
  } else if (o.boxes.empty()) {
    // As `haptic run` without --boxes: the tracker on the run's backend, its boxes.json read back.
    auto models = haptic::detect::make_detector(cli.detector, cli.backend, cli.device);
    const haptic::detect::DetectResult r = track_frames(open, cli.detector, o.progress, *models);
    haptic::detect::require_hands(r, name);
    out.boxes_json = haptic::detect::boxes_json(r.sides).dump() + "\n";
    opts.boxes = "boxes";
    opts.boxes_text = out.boxes_json;
    opts.boxes_detected = true;  // too few of them is the tracker's failure, said in its words
  }
  if (o.progress) opts.on_progress = [&](int64_t done, int64_t total) { o.progress("network", done, total); };
  std::unique_ptr<haptic::VideoSource> video = open(opts.skip_bad_images);
  const haptic::RunResult r = haptic::infer_video(opts, *m.net, m.mano, *video);
  for (const haptic::TrackResult& t : r.tracks) out.tracks.push_back(to_track(t));
  out.skipped = r.skipped;
  out.frames = r.frames;
  out.window = r.T;
  return out;
}

}  // namespace

RunOutput Model::run(const std::string& video, const RunOptions& o) {
  return detail::guarded([&] {
    std::lock_guard<std::mutex> lock(impl_->mu);
    return run_model(impl_->cli, impl_->m, o, video, file_opener(video));
  });
}

RunOutput Model::run(const Frames& video, const RunOptions& o) {
  return detail::guarded([&] {
    std::lock_guard<std::mutex> lock(impl_->mu);
    return run_model(impl_->cli, impl_->m, o, kFramesName, frames_opener(video));
  });
}

Arrays Model::forward(const ArrayView& img, const ArrayView& orig_img) {
  return detail::guarded([&] {
    std::lock_guard<std::mutex> lock(impl_->mu);
    haptic::ArrayMap in;
    in["img"] = detail::from_view(img, "forward: img");
    in["orig_img"] = detail::from_view(orig_img, "forward: orig_img");
    const haptic::ModelConfig& c = impl_->m.net->config();
    const haptic::WindowInput w = haptic::window_from_arrays(in, c, "forward inputs");
    return detail::to_api(haptic::outputs_to_arrays(impl_->m.net->run(w, true), c));
  });
}

}  // namespace haptic_vk
