// `haptic refine`: the paper's test-time optimisation of `haptic run` tracks against given 2D
// keypoints (issue 6), with Ceres, or AdamW as the paper did, and the same output files.
#include "host/camera/world_frame.h"
#include "host/command.h"
#include "host/outputs/glb_writer.h"
#include "host/outputs/side_view.h"
#include "host/outputs/track_files.h"
#include "host/refine/keypoints_file.h"
#include "host/refine/run_tracks.h"
#include "host/refine/solvers.h"
#include "host/progress.h"
#include "host/video_source.h"
#include "model/io/array.h"
#include "model/mano/mano_model.h"

#include <omp.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

namespace haptic {
namespace {

namespace fs = std::filesystem;
using namespace refine;

const char* kFooter = R"(Keypoints file (JSON), one entry per frame of the run for each track it names:
  {"tracks": {"<track id>": [ null | [[x, y, confidence] | null, ... 21 points], ... ]}}
  points in pixels of the original video frame, OpenPose order (0 wrist, 1-4 thumb, 5-8 index,
  9-12 middle, 13-16 ring, 17-20 pinky); null for a frame or point without a detection; points
  with confidence below --confidence are ignored. A run track that the file does not name is
  refined with the smoothness and prior terms alone.

Objective per track (all lengths in metres; means over the terms' own entries):
  E = 10 * mean_{observed t,k} |(n(X_tk) - n_tk) * Z_t|^2                      reprojection
    +  1 * mean_{t,k} |X_{t-1,k} - 2 X_tk + X_{t+1,k}|^2                       3D acceleration
    +  1 * mean_{t,k} |(n(X_{t-1,k}) - 2 n(X_tk) + n(X_{t+1,k})) * Z_t|^2       2D acceleration
    + 10 * mean_t (|tau_t - tau0_t|^2 + l^2 * mean_j |delta_tj|^2)            distance to the prediction
  X_tk camera-space joint (MANO + translation tau_t, x mirrored for a left hand); n(X) = (X/Z, Y/Z);
  n_tk = ((u - cx)/fx, (v - cy)/fx) the observed keypoint; Z_t the mean depth of frame t's predicted
  joints, so a 2D error counts as a length in the plane of the hand; R_tj = R0_tj * Exp(delta_tj)
  (16 axis-angle offsets: global orientation and 15 hand joints); l the mean bone length of the
  rest skeleton, so an angle counts as the distance it moves the next joint. Accelerations over
  every three consecutive valid frames. Betas fixed (--betas). Left hands are optimised in the
  network's (mirrored) frame; the outputs are mirrored back like `haptic run`'s.

Solvers: ceres (Levenberg-Marquardt, sparse normal Cholesky, automatic differentiation; at most
--iterations, default 100, stops on convergence) or adamw (the paper's baseline: lr 1e-3, betas
0.9/0.999, weight decay 0.01, --iterations default 1000, on the gradient of the same objective).
--compare also runs the other solver from the same start and prints both (outputs from --solver).

Outputs in --out, as `haptic run`'s: <id>.npz, <id>.json, <id>.glb (and <id>_side.mp4 with
--videos) with the refined rotations, translations, joints, vertices and keypoints; pred_cam and
boxes as the run gave them; summary.json with the loss terms before and after, the solver,
iterations and time, and the keypoint error and accelerations before and after.
)";

struct Opts {
  std::string run, keypoints, out, mano, solver = "ceres", betas = "track-mean";
  int iterations = 0, threads = 0;
  double confidence = 0.3, fps = 0;
  bool compare = false, videos = false, quiet = false, verbose = false;
};

ManoModel load_hand_model(const Opts& o, const RunFolder& run) {
  if (!o.mano.empty()) return load_mano(o.mano);
  if (run.summary.is_object() && run.summary.contains("hand_model") && run.summary["hand_model"].is_string()) {
    const std::string p = run.summary["hand_model"].get<std::string>();
    if (fs::exists(p)) return load_mano(p);
    throw InputError(o.run + "/summary.json: the run's hand model '" + p +
                     "' is not there (relative to this folder?); pass --mano FILE");
  }
  throw InputError(o.run + ": the run's summary.json names no hand model; pass --mano FILE");
}

float output_fps(const Opts& o, const RunFolder& run) {
  if (o.fps > 0) return float(o.fps);
  if (run.summary.is_object() && run.summary.contains("video") && run.summary["video"].is_string()) {
    const std::string v = run.summary["video"].get<std::string>();
    if (fs::exists(v)) {
      try {
        return float(VideoSource(v).fps());
      } catch (const InputError&) {
      }
    }
  }
  return 30.f;
}

nlohmann::json terms_json(const TermValues& v) {
  return {{"reprojection", v.reprojection}, {"accel_3d", v.accel_3d}, {"accel_2d", v.accel_2d},
          {"prior", v.prior}, {"total", v.total}};
}

nlohmann::json stats_json(const TrackStats& s) {
  return {{"keypoints_used", s.points}, {"keypoint_error_px", s.points ? nlohmann::json(s.keypoint_error_px) : nlohmann::json(nullptr)},
          {"accel_3d_mm_per_frame2", s.accel_3d_mm}, {"accel_2d_px_per_frame2", s.accel_2d_px}};
}

nlohmann::json report_json(const SolveReport& r) {
  return {{"solver", r.solver}, {"iterations", r.iterations}, {"seconds", r.seconds},
          {"initial", terms_json(r.initial)}, {"final", terms_json(r.final)}, {"message", r.message}};
}

void print_row(const std::string& id, const SolveReport& r, const TrackStats& before, const TrackStats& after) {
  std::printf("%-10s %-6s %6d %9.3f %12.4e %12.4e %9.3f %9.3f %9.3f %9.3f\n", id.c_str(), r.solver.c_str(),
              r.iterations, r.seconds, r.initial.total, r.final.total, before.keypoint_error_px,
              after.keypoint_error_px, before.accel_3d_mm, after.accel_3d_mm);
}

// Without --keypoints: those the hand tracker found when the run was made from a video alone.
std::string keypoints_path(const Opts& o) {
  if (!o.keypoints.empty()) return o.keypoints;
  const fs::path detected = fs::path(o.run) / "inputs" / "keypoints.json";
  if (!fs::exists(detected))
    throw InputError("--keypoints: not given, and " + detected.string() +
                     " (written when `haptic run` detects the hands itself) is not there");
  return detected.string();
}

void run_refine(Opts o) {
  o.keypoints = keypoints_path(o);
  if (fs::exists(o.out) && fs::exists(o.run) && fs::equivalent(o.out, o.run))
    throw InputError("--out " + o.out + ": is the --run folder; write the refined tracks elsewhere");
  const int threads = o.threads > 0 ? o.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  omp_set_num_threads(threads);

  // Every input is read and checked before anything is computed or written.
  const RunFolder run = read_run_folder(o.run);
  const ManoModel model = load_hand_model(o, run);
  if (model.nb != 10)
    throw InputError(model.source + ": the hand model has " + std::to_string(model.nb) +
                     " shape coefficients, the run's betas 10");
  const ref::ManoRef mano(model);
  const KeypointsFile kp = read_keypoints_file(o.keypoints, model.num_out_joints());
  std::map<std::string, int> frames;
  for (const auto& t : run.tracks) {
    frames[t.id] = t.frames;
    if (t.K != model.num_out_joints() || t.V != model.V)
      throw InputError(o.run + "/" + t.id + ".npz: " + std::to_string(t.K) + " joints and " + std::to_string(t.V) +
                       " vertices, the hand model (" + model.source + ") " + std::to_string(model.num_out_joints()) +
                       " and " + std::to_string(model.V) + " (pass the run's hand model with --mano)");
  }
  check_keypoints_against_run(kp, frames, o.keypoints);

  const SolverKind kind = o.solver == "adamw" ? SolverKind::AdamW : SolverKind::Ceres;
  const BetasMode betas = o.betas == "per-frame" ? BetasMode::PerFrame : BetasMode::TrackMean;
  std::vector<TrackResult> outs;
  nlohmann::json tracks_json = nlohmann::json::object();
  if (!o.quiet)
    std::printf("%-10s %-6s %6s %9s %12s %12s %9s %9s %9s %9s\n", "track", "solver", "iters", "seconds", "loss0",
                "loss", "2D px0", "2D px", "acc mm0", "acc mm");
  for (const TrackResult& t : run.tracks) {
    auto it = kp.tracks.find(t.id);
    const TrackKeypoints* tk = it == kp.tracks.end() ? nullptr : &it->second;
    if (!tk && !o.quiet)
      std::fprintf(stderr, "refine: track '%s' has no keypoints in %s: smoothness and prior terms only\n",
                   t.id.c_str(), o.keypoints.c_str());
    const TrackInput in = track_input(t, tk, o.confidence, betas);
    const TrackStats before = track_stats(t, tk, o.confidence);
    nlohmann::json tj;
    tj["frames"] = t.frames;
    tj["has_keypoints"] = tk != nullptr;
    SolveOptions so;
    so.iterations = o.iterations;
    so.threads = threads;
    so.verbose = o.verbose;
    // A progress line per solve on stderr (--compare runs both solvers: ~80 s a track for AdamW
    // at 1000 steps, issue 15); Ceres may stop before its most iterations, on convergence.
    const auto solve_with_progress = [&](TrackObjective& ob, SolveOptions sopt) {
      const char* name = sopt.solver == SolverKind::Ceres ? "ceres" : "adamw";
      const int most = sopt.iterations > 0 ? sopt.iterations : default_iterations(sopt.solver);
      Progress p("haptic refine: " + t.id + " (" + name + ")", most, o.quiet || o.verbose, "iterations");
      sopt.on_iteration = [&p](int done, int) { p.update(done); };
      SolveReport rep = solve(ob, sopt);
      p.finish();
      return rep;
    };
    if (o.compare) {
      so.solver = kind == SolverKind::Ceres ? SolverKind::AdamW : SolverKind::Ceres;
      TrackObjective other(mano, in);
      const SolveReport r = solve_with_progress(other, so);
      const TrackStats after = track_stats(refined_track(t, in, other, mano), tk, o.confidence);
      if (!o.quiet) print_row(t.id, r, before, after);
      tj["compare"] = report_json(r);
      tj["compare"]["after"] = stats_json(after);
    }
    so.solver = kind;
    TrackObjective obj(mano, in);
    const SolveReport r = solve_with_progress(obj, so);
    TrackResult refined = refined_track(t, in, obj, mano);
    const TrackStats after = track_stats(refined, tk, o.confidence);
    if (!o.quiet) print_row(t.id, r, before, after);
    tj["observed_points"] = obj.observed_points();
    tj.update(report_json(r));
    tj["before"] = stats_json(before);
    tj["after"] = stats_json(after);
    tracks_json[t.id] = std::move(tj);
    outs.push_back(std::move(refined));
  }

  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (!fs::is_directory(o.out)) throw InputError("--out " + o.out + ": cannot create the output folder");
  const float fps = output_fps(o, run);
  for (size_t i = 0; i < outs.size(); ++i) {
    const TrackResult& t = outs[i];
    const std::string base = (fs::path(o.out) / t.id).string();
    write_track_npz(base + ".npz", t);
    write_track_json(base + ".json", t);
    write_track_glb(base + ".glb", t, fps);
    if (o.videos) write_side_video(base + "_side.mp4", t, 640, 480, fps, int(i));
    if (o.videos && track_camera_moves(t)) write_world_side_video(base + "_world_side.mp4", t, 640, 480, fps, int(i));
  }
  nlohmann::json s;
  if (run.summary.is_object())
    for (const char* key : {"device", "backend", "video", "boxes", "frames", "uplift", "intrinsics", "weights", "hand_model", "demo", "camera"})
      if (run.summary.contains(key)) s[key] = run.summary[key];
  s["hand_model"] = model.source;
  s["tracks"] = nlohmann::json::array();
  for (const auto& t : outs) s["tracks"].push_back({{"id", t.id}, {"side", t.left ? "left" : "right"}});
  s["refine"] = {{"run", o.run}, {"keypoints", o.keypoints}, {"solver", o.solver}, {"confidence", o.confidence},
                 {"betas", o.betas}, {"threads", threads},
                 {"weights", {{"reprojection", 10}, {"accel_3d", 1}, {"accel_2d", 1}, {"prior", 10}}},
                 {"tracks", tracks_json}};
  write_summary_json((fs::path(o.out) / "summary.json").string(), s);
  if (!o.quiet)
    std::printf("loss: the objective E (see --help); 2D px: mean keypoint error in pixels; acc mm: mean 3D joint "
                "acceleration in mm/frame^2 (0: before, else after)\noutputs in %s\n",
                o.out.c_str());
}

const Command kRefine("refine", [](CLI::App& app) {
  auto* c = app.add_subcommand("refine", "test-time optimisation of `haptic run` tracks against 2D keypoints");
  c->footer(kFooter);
  auto o = std::make_shared<Opts>();
  c->add_option("--run", o->run, "a `haptic run` output folder (<track>.npz, summary.json)")->required();
  c->add_option("--keypoints", o->keypoints,
                 "2D keypoints JSON (schema below; default: RUN/inputs/keypoints.json, which `haptic run` "
                 "writes when it detects the hands itself)");
  c->add_option("--out", o->out, "output folder for the refined tracks")->required();
  c->add_option("--mano", o->mano, "hand model (default: the one named in the run's summary.json)");
  c->add_option("--solver", o->solver, "ceres or adamw (the paper's baseline)")
      ->check(CLI::IsMember({"ceres", "adamw"}))
      ->capture_default_str();
  c->add_option("--iterations", o->iterations, "iterations (0: ceres 100 at most, adamw 1000)")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  c->add_option("--confidence", o->confidence, "keypoints with a lower confidence are ignored")->capture_default_str();
  c->add_option("--betas", o->betas, "track-mean: one shape per track (the mean of the run's); per-frame: the run's")
      ->check(CLI::IsMember({"track-mean", "per-frame"}))
      ->capture_default_str();
  c->add_option("--threads", o->threads, "threads (0: all cores)")->check(CLI::Range(0, 1024));
  c->add_option("--fps", o->fps, "frame rate of the .glb animation (default: the run's video, else 30)");
  c->add_flag("--compare", o->compare, "also run the other solver from the same start and report both");
  c->add_flag("--videos", o->videos, "also write <id>_side.mp4 (off by default)");
  c->add_flag("--quiet", o->quiet, "no table on stdout");
  c->add_flag("--verbose", o->verbose, "the solvers' progress on stdout");
  c->callback([o] { run_refine(*o); });
});

}  // namespace
}  // namespace haptic
