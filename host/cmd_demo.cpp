// `haptic demo`: the embedded default. Makes a synthetic video of two moving synthetic hands,
// their boxes and a small random-weight model, runs the whole `haptic run` pipeline on it and
// scores the result against the known trajectories. Its numbers are not real estimates.
#include "host/command.h"
#include "host/demo_scene.h"
#include "host/run_folder.h"
#include "host/run_options.h"
#include "host/run_pipeline.h"

#include <cstdio>
#include <filesystem>
#include <memory>

namespace haptic {
namespace {

const char* kBanner =
    "haptic demo: the network here has RANDOM weights and the hand is a synthetic model, so the\n"
    "estimates below are NOT real hand estimates; the demo exercises the whole pipeline.\n"
    "For real results: haptic convert --checkpoint <official HaPTIC .ckpt> --mano MANO_RIGHT.pkl\n"
    "  --out haptic.safetensors, then haptic run --video V --weights haptic.safetensors --out DIR\n"
    "  (the built-in hand tracker finds the hands; --boxes FILE gives your own)\n";

struct DemoCli {
  RunCli run;
  int frames = 36;
  uint64_t seed = 1;
  bool moving_camera = false;
};

const Command kDemo("demo", [](CLI::App& app) {
  auto* c = app.add_subcommand("demo", "the whole pipeline on a synthetic video with a random-weight model");
  auto o = std::make_shared<DemoCli>();
  o->run.out = "haptic_demo";
  c->add_option("--out", o->run.out, "output folder (default ./haptic_demo)");
  c->add_option("--frames", o->frames, "length of the synthetic video")->check(CLI::Range(2, 2000));
  c->add_option("--seed", o->seed, "seed of the scene, the hand model and the weights");
  c->add_flag("--moving-camera", o->moving_camera,
              "the camera sweeps (yaw/pitch) and shifts over a static wall; its true poses are written "
              "to inputs/camera_poses.json (4x4 world-to-camera per frame)");
  add_run_options(*c, o->run, false);
  c->add_flag("--force", o->run.force, "replace a non-empty --out that holds no earlier run's outputs (default: refuse)");
  c->callback([o] {
    std::fputs(kBanner, stderr);
    namespace fs = std::filesystem;
    RunCli cli = o->run;
    RunOptions opts = to_run_options(cli);
    // The scene's inputs are made inside the staging folder, so they arrive with the outputs.
    RunOutputFolder folder(cli.out, cli.force);
    const std::string inputs = (fs::path(folder.staging()) / "inputs").string();
    resolve_run_backend(cli);
    const DemoCameraPath camera_path;
    DemoScene scene = make_demo_scene(inputs, o->seed, o->frames, o->moving_camera ? &camera_path : nullptr);
    cli.video = scene.video;
    cli.boxes = scene.boxes;
    cli.weights = scene.weights;
    LoadedModel m = load_model(cli);
    opts.video = cli.video;
    opts.boxes = cli.boxes;
    opts.summary_extra["weights"] = {{"path", scene.weights}, {"fnv1a64", m.weights_hash},
                                     {"note", "random weights: not real estimates"}};
    opts.summary_extra["hand_model"] = m.mano.source;
    opts.summary_extra["backend"] = cli.backend;
    opts.summary_extra["backend_choice"] = cli.backend_why;
    opts.summary_extra["precision"] = cli.precision;
    opts.summary_extra["precision_choice"] = cli.precision_why;
    opts.summary_extra["demo"] = true;
    RunResult r = run_video(opts, *m.net, m.mano, &folder);
    std::printf("demo: %lld frames, %zu tracks on %s (%s); %.2f frames/s end to end, network %.2f frames/s\n",
                (long long)r.frames, r.tracks.size(), m.net->device_name().c_str(), cli.backend.c_str(),
                r.times.wall > 0 ? r.frames / r.times.wall : 0.0,
                r.times.network > 0 ? r.frames / r.times.network : 0.0);
    std::printf("outputs in %s:", o->run.out.c_str());
    for (const auto& t : r.tracks)
      std::printf(" %s.npz %s.json %s.glb%s", t.id.c_str(), t.id.c_str(), t.id.c_str(),
                  cli.no_videos ? "" : (" " + t.id + "_side.mp4").c_str());
    std::printf("%s summary.json\n", cli.no_videos ? "" : " overlay.mp4");
    const std::string truth = (fs::path(folder.final_dir()) / fs::path(scene.truth).lexically_relative(folder.staging())).string();
    std::printf("score against the true paths: haptic eval --pred %s --gt %s\n", o->run.out.c_str(), truth.c_str());
    if (!scene.poses.empty())
      std::printf("true camera poses (world = first frame's camera): %s\n",
                  (fs::path(folder.final_dir()) / fs::path(scene.poses).lexically_relative(folder.staging())).c_str());
  });
});

}  // namespace
}  // namespace haptic
