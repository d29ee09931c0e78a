// `haptic batch`: `haptic run` over a manifest of videos with one loaded model; decoding on
// worker threads while the device computes, windows of several videos in one device call,
// failures recorded and skipped, resumable, shardable across machines (docs/batch.md).
#include "host/batch/batch_runner.h"
#include "host/batch/device_fit.h"
#include "host/batch/manifest.h"
#include "host/batch/report.h"
#include "host/batch/shard.h"
#include "host/command.h"
#include "host/run_folder.h"
#include "host/run_options.h"
#include "model/io/array.h"
#include "model/io/weights.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <thread>

namespace haptic {
namespace {

struct BatchCli {
  RunCli run;
  std::string manifest, shard;
  int jobs = 0, batch_clips = 0;
  bool force = false, merge = false;
};

// Clips per device call when not given: a CPU device (the cpu backend, lavapipe) is busy with
// one window already and measured no faster with more (docs/batch.md), so it takes one window
// per call, as `haptic run` does; a GPU groups up to 16 clips. Either way no more than the
// device's buffer limit allows.
int choose_batch_clips(const BatchCli& o, const DeviceFit& fit) {
  if (o.batch_clips) {
    if (o.batch_clips > fit.max_clips && !o.run.quiet)
      std::fprintf(stderr, "haptic batch: --batch-clips %d lowered to %d: a call of more clips needs a device "
                   "buffer over the device's %llu MiB (maxStorageBufferRange)\n",
                   o.batch_clips, fit.max_clips, (unsigned long long)(fit.max_buffer >> 20));
    return std::min(o.batch_clips, fit.max_clips);
  }
  if (o.run.backend == "cpu" || fit.cpu_device) return 1;
  return std::min(16, fit.max_clips);
}

const Command kBatch("batch", [](CLI::App& app) {
  auto* c = app.add_subcommand("batch", "`haptic run` over a manifest of videos (resumable, shardable)");
  auto o = std::make_shared<BatchCli>();
  c->add_option("--manifest", o->manifest,
                "videos: text lines `video [boxes|-] [name] [fx fy cx cy]` or a JSON list of "
                "{video, boxes?, name?, intrinsics?, camera_poses?, camera_poses_format?, camera_poses_match?, "
                "camera_poses_t0?, camera_poses_scale?, camera_motion?} (the camera fields are `haptic run`'s "
                "--camera-* options for that video, JSON only); paths relative to the manifest's folder; a "
                "video without boxes has its hands detected first (kept in DIR/<name>/inputs/)");
  c->add_option("--weights", o->run.weights, "weights (.safetensors from `haptic convert`)");
  c->add_option("--out", o->run.out, "output folder: DIR/<name>/ per video, summary and failures")->required();
  c->add_option("--shard", o->shard, "I/N: this process takes manifest entries with index % N == I (0-based)");
  c->add_option("--jobs", o->jobs, "decoding/preprocessing threads (default: half the CPU cores, at least 1)")
      ->check(CLI::Range(1, 256));
  c->add_option("--batch-clips", o->batch_clips,
                "most clips (track windows, of any videos) per device call (default: 16 on a GPU, 1 on a "
                "CPU device; never more than the device's buffer limit allows)")
      ->check(CLI::Range(1, 1024));
  c->add_flag("--force", o->force, "recompute videos whose outputs are already complete");
  c->add_flag("--merge", o->merge, "gather every shard's summary and failures in --out into summary.json "
                                   "and failures.json (with --manifest: also list videos not complete)");
  add_run_options(*c, o->run, false);
  add_camera_motion_option(*c, o->run.camera,
                           "for entries that give neither camera_poses nor camera_motion (an entry's own "
                           "camera_motion wins; an entry with camera_poses keeps its poses): ");
  detect::add_detect_options(*c, o->run.detector, "--detector-model");
  c->callback([o] {
    namespace fs = std::filesystem;
    RunCli& r = o->run;
    if (o->merge) {
      std::vector<ManifestEntry> entries;
      if (!o->manifest.empty()) entries = read_manifest(o->manifest);
      MergedReport m = merge_batch_reports(r.out, o->manifest.empty() ? nullptr : &entries);
      std::fputs(describe_summary(m.summary).c_str(), stdout);
      for (const auto& p : m.problems) std::printf("  problem: %s\n", p.c_str());
      std::printf("  %zu failure(s); report: %s\n", m.failures.size(),
                  (fs::path(r.out) / "summary.json").string().c_str());
      return;
    }
    if (o->manifest.empty()) throw InputError("--manifest is required (or --merge to gather shard reports)");
    if (r.weights.empty()) throw InputError("--weights is required");
    const Shard shard = o->shard.empty() ? Shard{} : parse_shard(o->shard);
    const std::vector<ManifestEntry> all = read_manifest(o->manifest);
    const std::vector<ManifestEntry> mine = select_shard(all, shard);
    const RunOptions checked = to_run_options(r);  // the options' values, before any work
    (void)checked;
    check_weights_file(r.weights);  // its header: a checkpoint or a file cut short, before --out is made
    std::error_code ec;
    if (r.out.empty()) throw InputError("--out: empty path (expected an output folder)");
    if (fs::exists(r.out, ec) && !fs::is_directory(r.out, ec))
      throw InputError("--out " + r.out + ": exists and is not a folder");
    fs::create_directories(r.out, ec);
    if (!fs::is_directory(r.out))
      throw InputError("--out " + r.out + ": cannot create the output folder (" +
                       (ec ? ec.message() : std::string("not a folder")) + ")");
    probe_writable_folder(r.out, "--out " + r.out);

    resolve_run_backend(r);
    const DeviceFit limits = r.backend == "vulkan" ? probe_vulkan_device(r.device) : DeviceFit{};
    LoadedModel m = load_model(r);
    BatchOptions bo;
    bo.run = to_run_options(r);
    bo.out = r.out;
    bo.camera_motion = r.camera.motion;
    const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
    bo.jobs = o->jobs ? o->jobs : int(std::max(1u, cores / 2));
    const int T = r.window ? *r.window : m.net->config().dec.num_frames;
    const DeviceFit fit = fit_clips(limits, m.net->config(), T);
    bo.max_clips = choose_batch_clips(*o, fit);
    bo.device_clip_limit = fit.fits;
    bo.device_buffer_limit = fit.max_buffer;
    bo.force = o->force;
    bo.quiet = r.quiet;
    bo.backend = r.backend;
    const std::string& weights_hash = m.weights_hash;
    bo.run.summary_extra["weights"] = {{"path", r.weights}, {"fnv1a64", weights_hash}};
    bo.run.summary_extra["hand_model"] = m.mano.source;
    bo.run.summary_extra["backend"] = r.backend;
    bo.run.summary_extra["backend_choice"] = r.backend_why;
    bo.run.summary_extra["precision"] = r.precision;
    bo.run.summary_extra["precision_choice"] = r.precision_why;
    // "f16" as before --precision existed, so that earlier batches still resume; bf16 numbers
    // differ from both, so it gets its own key.
    bo.model_fingerprint = {{"weights_fnv1a64", weights_hash}, {"hand_model", m.mano.source},
                            {"f16", r.precision == "f16"}};
    if (r.precision == "bf16") bo.model_fingerprint["bf16"] = true;

    // The hand tracker, only when some video comes without boxes.
    std::unique_ptr<detect::InputDetector> detector;
    if (std::any_of(mine.begin(), mine.end(), [](const ManifestEntry& e) { return e.boxes.empty(); })) {
      detector = std::make_unique<detect::InputDetector>(r.detector, r.backend, r.device);
      bo.detector = detector.get();
      bo.detector_fingerprint = {{"model", r.detector.model}, {"max_hands", r.detector.max_hands}};
    }
    BatchResult res = run_batch(mine, bo, *m.net, m.mano);
    BatchContext ctx;
    ctx.manifest = o->manifest;
    ctx.out = r.out;
    ctx.shard = shard;
    ctx.jobs = bo.jobs;
    ctx.max_clips = bo.max_clips;
    ctx.extra = {{"weights", bo.run.summary_extra["weights"]}, {"hand_model", m.mano.source}, {"backend", r.backend}, {"precision", r.precision}};
    const std::string summary = write_batch_reports(res, ctx);
    if (!r.quiet) {
      std::fputs(describe_summary(batch_summary(res, ctx)).c_str(), stderr);
      std::fprintf(stderr, "  report: %s\n", summary.c_str());
    }
  });
});

}  // namespace
}  // namespace haptic
