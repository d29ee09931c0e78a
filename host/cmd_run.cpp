// `haptic run`: a video (file or folder of images) and its hand boxes in, per-track 4D hand
// trajectories and their files out (SPEC §3-§5).
#include "host/command.h"
#include "host/run_folder.h"
#include "host/run_options.h"
#include "host/run_pipeline.h"

#include <cstdio>
#include <memory>

namespace haptic {
namespace {

const Command kRun("run", [](CLI::App& app) {
  auto* c = app.add_subcommand("run", "video + boxes in, 4D hand trajectories out");
  auto o = std::make_shared<RunCli>();
  add_run_options(*c, *o, true);
  c->callback([o] {
    // Every check that needs no model comes first: the options, then the output folder.
    RunOptions opts = to_run_options(*o);
    RunOutputFolder folder(opts.out, opts.force);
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
