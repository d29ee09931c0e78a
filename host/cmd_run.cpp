// `haptic run`: a video (file or folder of images) and its hand boxes in (without boxes, the
// hand tracker finds them first), per-track 4D hand trajectories and their files out (SPEC §3-§5).
#include "host/boxes_file.h"
#include "host/command.h"
#include "host/run_folder.h"
#include "host/run_options.h"
#include "host/run_pipeline.h"
#include "model/io/weights.h"

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>

namespace haptic {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

void check_readable(const std::string& path, const char* what) {
  if (!std::ifstream(path, std::ios::binary))
    throw InputError(std::string(what) + " " + path + ": cannot be opened (" + std::strerror(errno) + ")");
}

const Command kRun("run", [](CLI::App& app) {
  auto* c = app.add_subcommand("run", "video (+ boxes, else detected) in, 4D hand trajectories out");
  auto o = std::make_shared<RunCli>();
  add_run_options(*c, *o, true);
  c->callback([o] {
    const auto t_start = Clock::now();
    // Every check that needs no model comes first: the options, the weights' header, the output folder.
    RunOptions opts = to_run_options(*o);
    // The tracker runs for minutes on a long video and loading ViT-H takes seconds: a weight
    // file that is a checkpoint, cut short or misshapen is found from its header first.
    check_weights_file(o->weights);
    if (!o->mano.empty()) check_readable(o->mano, "--mano");
    RunOutputFolder folder(opts.out, opts.force);
    resolve_run_backend(*o);
    if (!opts.camera.poses.empty()) check_readable(opts.camera.poses, "--camera-poses");
    // The detection took as long as the rest of a run: when it leaves no track it is kept, so
    // that it can be looked at, run again with a lower --min-track-frames or passed back.
    const auto too_few = [&folder](const TooFewHands& e) {
      const std::string kept = folder.keep_inputs();
      return InputError(std::string(e.what()) +
                        (kept.empty() ? std::string("; lower it, or give boxes with --boxes")
                                      : "; the detection is kept in " + kept + "/ (boxes.json, keypoints.json): "
                                        "look at it, lower --min-track-frames, or pass it back with --boxes " +
                                        kept + "/boxes.json"));
    };
    if (opts.boxes.empty()) {
      detect::InputDetector detector(o->detector, o->backend, o->device);
      const detect::DetectedInputs in = detector.detect(
          opts.video, (std::filesystem::path(folder.staging()) / "inputs").string(), opts.quiet);
      opts.boxes = in.boxes;
      opts.boxes_detected = true;
      opts.summary_extra["detection"] = in.summary;
      opts.detect_seconds = since(t_start);  // with the checks before it: milliseconds
      try {
        require_a_track(opts, read_boxes_file(in.boxes), in.summary.value("frames", int64_t(0)));
      } catch (const TooFewHands& e) {
        throw too_few(e);  // before the weights are loaded
      }
    } else {
      // Boxes a failed run kept in DIR/inputs/, passed back: DIR is replaced at the end, so they
      // are carried into the new folder first.
      opts.boxes = folder.carry_inputs(opts.boxes);
    }
    const auto t_load = Clock::now();
    LoadedModel m = load_model(*o);
    opts.load_seconds = since(t_load);
    opts.summary_extra["weights"] = {{"path", o->weights}, {"fnv1a64", m.weights_hash}};
    opts.summary_extra["hand_model"] = m.mano.source;
    opts.summary_extra["backend"] = o->backend;
    opts.summary_extra["backend_choice"] = o->backend_why;
    opts.summary_extra["precision"] = o->precision;
    opts.summary_extra["precision_choice"] = o->precision_why;
    RunResult r;
    try {
      r = run_video(opts, *m.net, m.mano, &folder);
    } catch (const TooFewHands& e) {
      throw too_few(e);
    }
    if (!o->quiet) std::fprintf(stderr, "%s\n", run_summary_line(r, folder.final_dir(), m.net->device_name()).c_str());
  });
});

}  // namespace
}  // namespace haptic
