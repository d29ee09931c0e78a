// `haptic run`: a video (file or folder of images) and its hand boxes in (without boxes, the
// hand tracker finds them first), per-track 4D hand trajectories and their files out (SPEC §3-§5).
#include "host/command.h"
#include "host/run_folder.h"
#include "host/run_options.h"
#include "host/run_pipeline.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>

namespace haptic {
namespace {

void check_readable(const std::string& path, const char* what) {
  if (!std::ifstream(path, std::ios::binary))
    throw InputError(std::string(what) + " " + path + ": cannot be opened (" + std::strerror(errno) + ")");
}

const Command kRun("run", [](CLI::App& app) {
  auto* c = app.add_subcommand("run", "video (+ boxes, else detected) in, 4D hand trajectories out");
  auto o = std::make_shared<RunCli>();
  add_run_options(*c, *o, true);
  c->callback([o] {
    // Every check that needs no model comes first: the options, then the output folder.
    RunOptions opts = to_run_options(*o);
    RunOutputFolder folder(opts.out, opts.force);
    resolve_run_backend(*o);
    if (!opts.camera.poses.empty()) check_readable(opts.camera.poses, "--camera-poses");
    if (opts.boxes.empty()) {
      // The tracker runs for minutes on a long video: a weight file that cannot be read is
      // found before it, not after.
      check_readable(o->weights, "--weights");
      if (!o->mano.empty()) check_readable(o->mano, "--mano");
      detect::InputDetector detector(o->detector, o->backend, o->device);
      const detect::DetectedInputs in = detector.detect(
          opts.video, (std::filesystem::path(folder.staging()) / "inputs").string(), opts.quiet);
      opts.boxes = in.boxes;
      opts.summary_extra["detection"] = in.summary;
    }
    LoadedModel m = load_model(*o);
    opts.summary_extra["weights"] = {{"path", o->weights}, {"fnv1a64", m.weights_hash}};
    opts.summary_extra["hand_model"] = m.mano.source;
    opts.summary_extra["backend"] = o->backend;
    opts.summary_extra["backend_choice"] = o->backend_why;
    RunResult r = run_video(opts, *m.net, m.mano, &folder);
    if (!o->quiet)
      std::fprintf(stderr, "haptic run: %lld frames, %zu track(s) -> %s: %.2f frames/s end to end "
                   "(network %.2f frames/s on %s)\n",
                   (long long)r.frames, r.tracks.size(), folder.final_dir().c_str(),
                   r.times.wall > 0 ? r.frames / r.times.wall : 0.0,
                   r.times.network > 0 ? r.frames / r.times.network : 0.0, m.net->device_name().c_str());
  });
});

}  // namespace
}  // namespace haptic
