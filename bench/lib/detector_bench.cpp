// The MediaPipe Hands models (palm detection, hand landmarks; full and lite) on each backend in
// the same run: the CPU path with one thread and with its whole pool, the Vulkan device (batch 1,
// and the landmark model at batch 2: a frame has up to two hands), and the independent runner
// (tfjs-tflite: TFLite + XNNPACK in WASM, one thread, under node). Then the tracker's worst
// frame (palm full + two landmark full passes) per backend, and what it costs beside the HaPTIC
// network's time per frame measured by the end-to-end part of the same run.
//
// The input is a fixed seeded pattern (smooth gradients plus seeded noise, in [0, 1]), not a
// photo: the graphs' cost does not depend on the pixel values (no data-dependent branches).
#include "bench/lib/bench.h"
#include "model/ref/cpu_isa.h"
#include "model/detector/cpu_pool.h"
#include "model/detector/graph_cpu.h"
#include "model/detector/graph_vk.h"
#include "model/io/detector_models.h"
#include "model/io/tflite.h"
#include "model/ops/device.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#ifndef HAPTIC_SOURCE_DIR
#define HAPTIC_SOURCE_DIR "."
#endif

namespace haptic::bench {

namespace {

namespace fs = std::filesystem;

struct ModelSpec {
  const char* name;
  int side;  // input H = W
  bool landmark;
};
constexpr ModelSpec kModels[] = {{"palm_detection_full", 192, false},
                                 {"hand_landmark_full", 224, true},
                                 {"palm_detection_lite", 192, false},
                                 {"hand_landmark_lite", 224, true}};
constexpr int kHands = 2;  // landmark passes in the tracker's worst frame (--max-hands default)

// `images` copies of one side x side x 3 image in [0, 1]: two gradients, a ring and seeded
// noise, so no channel is constant and nothing is zero.
std::vector<float> pattern(int side, int images, uint32_t seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<float> noise(-0.08f, 0.08f);
  const size_t per = size_t(side) * side * 3;
  std::vector<float> v(per * size_t(images));
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x) {
      const float u = float(x) / side, w = float(y) / side;
      const float r = std::sqrt((u - 0.5f) * (u - 0.5f) + (w - 0.5f) * (w - 0.5f));
      const float base[3] = {0.3f + 0.5f * u, 0.2f + 0.6f * w, 0.5f + 0.4f * std::cos(12.f * r)};
      for (int c = 0; c < 3; ++c)
        v[(size_t(y) * side + x) * 3 + c] = std::clamp(base[c] + noise(g), 0.f, 1.f);
    }
  for (int i = 1; i < images; ++i) std::copy_n(v.begin(), per, v.begin() + std::ptrdiff_t(per) * i);
  return v;
}

// Runs f on one thread. The CPU path's pool is sized once per process (OMP_NUM_THREADS), but a
// parallel_for called from inside a pool job runs serially (cpu_pool.h): f runs as index 0 of a
// two-index job whose other index does nothing, so every operator inside it runs on the thread
// that claimed index 0 while the others sleep. The CPU time beside the wall time shows it.
void on_one_thread(const std::function<void()>& f) {
  detector::parallel_for(2, [&](long i) {
    if (i == 0) f();
  });
}

std::string env(const char* k) {
  const char* v = std::getenv(k);
  return v ? v : "";
}

// --- The independent runner (tests/tflite_runner/run_tflite.js, as tests/py/tflite_runner.py
// finds and calls it) ------------------------------------------------------------------------

struct Runner {
  std::string node, dir, script;
};

// The runner where tools/setup_tflite_runner.sh puts it, or why it cannot run.
std::optional<Runner> find_runner(std::string& why) {
  Runner r;
  r.node = env("HAPTIC_NODE");
  if (!r.node.empty() && access(r.node.c_str(), X_OK) != 0) {
    why = "HAPTIC_NODE=" + r.node + " is not an executable";
    return std::nullopt;
  }
  if (r.node.empty()) {
    std::istringstream path(env("PATH"));
    for (std::string d; std::getline(path, d, ':');)
      if (!d.empty() && access((d + "/node").c_str(), X_OK) == 0) {
        r.node = d + "/node";
        break;
      }
  }
  if (r.node.empty()) {
    why = "node not found (apt-get install nodejs npm, or tools/setup.sh)";
    return std::nullopt;
  }
  r.dir = env("HAPTIC_TFLITE_RUNNER");
  if (r.dir.empty()) {
    const std::string cache = !env("XDG_CACHE_HOME").empty() ? env("XDG_CACHE_HOME")
                              : !env("HOME").empty()         ? env("HOME") + "/.cache"
                                                             : "";
    if (cache.empty()) {
      why = "neither HAPTIC_TFLITE_RUNNER, XDG_CACHE_HOME nor HOME is set";
      return std::nullopt;
    }
    r.dir = cache + "/haptic-vk/tflite-runner";
  }
  if (!fs::is_regular_file(r.dir + "/node_modules/@tensorflow/tfjs-tflite/wasm/tflite_web_api_cc_simd.wasm")) {
    why = "the tfjs-tflite runner is not installed in " + r.dir + " (run tools/setup_tflite_runner.sh)";
    return std::nullopt;
  }
  r.script = std::string(HAPTIC_SOURCE_DIR) + "/tests/tflite_runner/run_tflite.js";
  if (!fs::is_regular_file(r.script)) {
    why = r.script + " not found (the source tree this bench was built from)";
    return std::nullopt;
  }
  return r;
}

struct RunnerTiming {
  double load_ms = 0;
  std::vector<double> ms, cpu_ms;  // per run, wall and the node process's CPU time
  double max_rel_diff = -1;        // output 0 of the first run against ours (-1: not compared)
};

std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// One node process: the model loaded once, then run on each of `count` images of `in`.
// `ours`: output 0 of our CPU path on the first image, compared with the runner's.
RunnerTiming run_runner(const Runner& r, const std::string& model_path, const tflite::Model& m,
                        const std::vector<float>& in, int count, std::span<const float> ours) {
  char tmpl[] = "/tmp/haptic_bench_tflite_XXXXXX";
  if (!mkdtemp(tmpl)) throw std::runtime_error("cannot make a temporary folder in /tmp");
  const std::string tmp = tmpl;
  struct Cleanup {
    std::string d;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(d, ec);
    }
  } cleanup{tmp};
  {
    std::ofstream f(tmp + "/inputs.f32", std::ios::binary);
    f.write(reinterpret_cast<const char*>(in.data()), std::streamsize(in.size() * sizeof(float)));
    if (!f) throw std::runtime_error(tmp + "/inputs.f32: cannot write");
  }
  const std::string cmd = "NODE_PATH=" + quoted(r.dir + "/node_modules") + " " + quoted(r.node) + " " +
                          quoted(r.script) + " " + quoted(model_path) + " " + quoted(tmp + "/inputs.f32") +
                          " " + std::to_string(count) + " " + quoted(tmp + "/out") + " 2>" +
                          quoted(tmp + "/stderr.txt");
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) throw std::runtime_error("cannot start " + r.node);
  std::string last;
  char buf[1 << 14];
  std::string line;
  while (std::fgets(buf, sizeof buf, p)) {
    line += buf;
    if (line.back() == '\n') {
      if (line[0] == '{') last = line;
      line.clear();
    }
  }
  if (!line.empty() && line[0] == '{') last = line;
  const int rc = pclose(p);
  if (rc != 0 || last.empty()) {
    std::ifstream e(tmp + "/stderr.txt");
    std::stringstream ss;
    ss << e.rdbuf();
    throw std::runtime_error("the tflite runner failed on " + model_path + " (status " + std::to_string(rc) +
                             "): " + ss.str());
  }
  const auto j = nlohmann::json::parse(last);
  RunnerTiming t;
  t.load_ms = j.at("load_ms").get<double>();
  t.ms = j.at("ms").get<std::vector<double>>();
  t.cpu_ms = j.at("cpu_ms").get<std::vector<double>>();
  if (t.ms.size() != size_t(count) || t.cpu_ms.size() != size_t(count))
    throw std::runtime_error("the tflite runner reported " + std::to_string(t.ms.size()) + " runs of " +
                             model_path + ", expected " + std::to_string(count));
  // Same input, same model: output 0 should agree (the tests hold it to 1e-4 relative).
  const std::string name = m.tensor(m.outputs.at(0)).name;
  std::ifstream f(tmp + "/out/" + name + ".f32", std::ios::binary);
  std::vector<float> theirs(ours.size());
  if (f.read(reinterpret_cast<char*>(theirs.data()), std::streamsize(theirs.size() * sizeof(float)))) {
    double scale = 0, diff = 0;
    for (size_t i = 0; i < ours.size(); ++i) {
      scale = std::max(scale, double(std::abs(theirs[i])));
      diff = std::max(diff, double(std::abs(theirs[i] - ours[i])));
    }
    t.max_rel_diff = scale > 0 ? diff / scale : diff;
  }
  return t;
}

// CPU threads of a row; "-" for a Vulkan device (its JSON: null).
std::string thr(int threads) { return threads > 0 ? std::to_string(threads) : "-"; }

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// --- Rows ------------------------------------------------------------------------------------

struct Bench {
  const Options& o;
  Sink& out;
  int repeats;

  void row(const std::string& model, const std::string& backend, const std::string& device, int threads,
           int batch, double wall_ms, double cpu_ms, long long macs_per_image, const std::string& note = "") {
    const double per_image = wall_ms / batch;
    const double gflop = 2.0 * double(macs_per_image) * batch * 1e-9;
    const double gflops = gflop / (wall_ms * 1e-3), per_cpu_s = gflop / (cpu_ms * 1e-3);
    std::printf("  %-20s %-12s %3s %5d %10.2f %10.2f %10.2f %8.1f %8.2f %8.2f  %s\n", model.c_str(),
                backend.c_str(), thr(threads).c_str(), batch, wall_ms, cpu_ms, per_image,
                double(macs_per_image) * 1e-6, gflops, per_cpu_s, note.c_str());
    std::fflush(stdout);
    nlohmann::json j = {{"kind", "detector"},
                        {"model", model},
                        {"backend", backend},
                        {"device", device},
                        {"threads", threads > 0 ? nlohmann::json(threads) : nlohmann::json()},
                        {"batch", batch},
                        {"ms", wall_ms},
                        {"cpu_ms", cpu_ms},
                        {"ms_per_image", per_image},
                        {"macs_per_image", macs_per_image},
                        {"gflops", gflops},
                        {"gflops_per_cpu_s", per_cpu_s},
                        {"repeats", repeats},
                        {"input", "seeded pattern"}};
    if (!note.empty()) j["note"] = note;
    out.line(j);
  }

  // Median wall and CPU ms of f, on one thread or on the pool.
  std::pair<double, double> time(const std::function<void()>& f, bool one_thread) {
    const WallCpu t = one_thread ? median_wall_cpu([&] { on_one_thread(f); }, repeats) : median_wall_cpu(f, repeats);
    return {t.wall_s * 1e3, t.cpu_s * 1e3};
  }
};

struct TrackerCost {
  std::string backend, device;  // backend as the e2e part names it ("cpu", "vulkan"), or the runner
  int threads = 0;
  double ms = 0, cpu_ms = 0;
  bool sum_of_parts = false;
};

}  // namespace

void run_detector(const Options& o, Sink& out, const E2eCosts& e2e) {
  Bench b{o, out, std::max(o.repeats, 1)};
  std::printf("\ndetector: MediaPipe Hands models, input a fixed seeded pattern (gradients + noise in "
              "[0, 1]), median of %d runs after one warm-up\n", b.repeats);
  // Every file found and checked first: one line and no rows when any is missing.
  std::map<std::string, std::string> paths;
  std::vector<ModelSpec> models;
  for (const ModelSpec& s : kModels) {
    if (o.quick && std::string(s.name).find("_full") == std::string::npos) continue;  // the tracker's default
    models.push_back(s);
  }
  try {
    for (const ModelSpec& s : models) paths[s.name] = detector_model_path(s.name, o.detector_models);
  } catch (const std::exception& e) {
    std::printf("detector rows skipped: %s\n", e.what());
    out.line({{"kind", "detector_skipped"}, {"why", e.what()}});
    return;
  }
  const int threads = detector::pool_threads();
  const std::string cpu_name = "cpu (" + ref::cpu_model_name() + ", detector pool " + std::to_string(threads) +
                               " threads)";
  std::printf("cpu: %s\n", cpu_name.c_str());
  std::unique_ptr<ops::Device> dev;
  std::string vk_name;
  try {
    dev = std::make_unique<ops::Device>(o.device);
    const auto& info = dev->ctx().info();
    vk_name = info.name;
    std::printf("vulkan: %s (%s, driver %s)\n", info.name.c_str(), info.type.c_str(), info.driver.c_str());
  } catch (const std::exception& e) {
    std::printf("vulkan detector rows skipped: %s\n", e.what());
  }
  std::string runner_why;
  const std::optional<Runner> runner = find_runner(runner_why);
  const int runner_reps = std::max(b.repeats, 5), runner_warm = 2;  // the first run sets XNNPACK up
  if (runner)
    std::printf("independent runner: %s %s (tfjs-tflite, 1 thread), one node process per model, %d warm-up "
                "+ %d timed runs\n", runner->node.c_str(), runner->script.c_str(), runner_warm, runner_reps);
  else
    std::printf("independent runner rows skipped: %s\n", runner_why.c_str());
  // GFLOP/s over wall time; "/cpu-s": over the process's CPU time, which a shared machine's
  // load inflates less (for a multi-thread row: per busy thread).
  std::printf("  %-20s %-12s %3s %5s %10s %10s %10s %8s %8s %8s\n", "model", "backend", "thr", "batch", "ms/call",
              "cpu ms", "ms/image", "Mmac/im", "GFLOP/s", "/cpu-s");

  // The tracker frame's graphs, kept from the rows.
  std::unique_ptr<detector::GraphCpu> palm_cpu, lm_cpu2;
  std::unique_ptr<detector::GraphVk> palm_vk, lm_vk2;
  std::map<std::string, double> runner_ms, runner_cpu_ms;  // per model, per image
  long long frame_macs = 0;

  for (const ModelSpec& s : models) {
    const std::string& path = paths[s.name];
    const tflite::Model m = tflite::read_tflite(path);
    const bool tracker_model = std::string(s.name).find("_full") != std::string::npos;
    std::vector<int> batches = {1};
    if (s.landmark) batches.push_back(kHands);
    long long macs1 = 0;
    std::vector<float> ours0;  // output 0 of the CPU path on the pattern, for the runner check
    for (int batch : batches) {
      auto g = std::make_unique<detector::GraphCpu>(m, batch);
      const long long macs = g->plan().macs() / batch;
      macs1 = macs;
      const std::vector<float> in = pattern(s.side, batch, 1);
      auto run = [&] { g->run(in.data()); };
      {
        const auto [w, c] = b.time(run, true);
        b.row(s.name, "cpu", cpu_name, 1, batch, w, c, macs);
      }
      if (threads > 1) {
        const auto [w, c] = b.time(run, false);
        b.row(s.name, "cpu", cpu_name, threads, batch, w, c, macs);
      }
      if (batch == 1) {
        const auto o0 = g->output(0);
        ours0.assign(o0.begin(), o0.end());
      }
      if (tracker_model) (s.landmark ? lm_cpu2 : palm_cpu) = std::move(g);
      if (dev) {
        auto v = std::make_unique<detector::GraphVk>(m, *dev, batch);
        const auto [w, c] = b.time([&] { v->run(in.data()); }, false);
        b.row(s.name, "vulkan", vk_name, 0, batch, w, c, macs, "cpu ms: the process, driver threads included");
        if (tracker_model) (s.landmark ? lm_vk2 : palm_vk) = std::move(v);
      }
    }
    if (tracker_model) frame_macs += macs1 * (s.landmark ? kHands : 1);
    if (runner) {
      try {
        const std::vector<float> in = pattern(s.side, runner_warm + runner_reps, 1);
        const RunnerTiming t = run_runner(*runner, path, m, in, runner_warm + runner_reps, ours0);
        const std::vector<double> ms(t.ms.begin() + runner_warm, t.ms.end()),
            cpu(t.cpu_ms.begin() + runner_warm, t.cpu_ms.end());
        const double w = median(ms), c = median(cpu);
        runner_ms[s.name] = w;
        runner_cpu_ms[s.name] = c;
        char note[160];
        std::snprintf(note, sizeof note, "load %.0f ms, first run %.0f ms, output 0 vs ours %.1e of max |x|",
                      t.load_ms, t.ms.empty() ? 0.0 : t.ms[0], t.max_rel_diff);
        b.row(s.name, "tfjs-tflite", "node tfjs-tflite 1 thread (XNNPACK, WASM)", 1, 1, w, c, macs1, note);
      } catch (const std::exception& e) {
        std::printf("  %-20s tfjs-tflite  failed: %s\n", s.name, e.what());
      }
    }
  }

  // --- The tracker's worst frame: palm full + two landmark full passes ---------------------
  if (!palm_cpu || !lm_cpu2) return;  // (quick and full runs both have the full models)
  std::printf("\ntracker frame: palm_detection_full + %d x hand_landmark_full (%.2f G multiply-adds, %.2f GFLOP); "
              "the palm pass and then one landmark call for both hands, as the tracker runs them\n",
              kHands, double(frame_macs) * 1e-9, 2.0 * double(frame_macs) * 1e-9);
  const std::vector<float> palm_in = pattern(192, 1, 1), lm_in = pattern(224, kHands, 2);
  std::vector<TrackerCost> costs;
  for (bool one : {true, false}) {
    if (!one && threads == 1) continue;
    const auto [w, c] = b.time([&] {
      palm_cpu->run(palm_in.data());
      lm_cpu2->run(lm_in.data());
    }, one);
    costs.push_back({"cpu", cpu_name, one ? 1 : threads, w, c, false});
  }
  if (palm_vk && lm_vk2) {
    const auto [w, c] = b.time([&] {
      palm_vk->run(palm_in.data());
      lm_vk2->run(lm_in.data());
    }, false);
    costs.push_back({"vulkan", vk_name, 0, w, c, false});
  }
  if (runner_ms.count("palm_detection_full") && runner_ms.count("hand_landmark_full"))
    costs.push_back({"tfjs-tflite", "node tfjs-tflite 1 thread (XNNPACK, WASM)", 1,
                     runner_ms["palm_detection_full"] + kHands * runner_ms["hand_landmark_full"],
                     runner_cpu_ms["palm_detection_full"] + kHands * runner_cpu_ms["hand_landmark_full"], true});
  std::printf("  %-12s %3s %10s %10s %9s %8s %8s\n", "backend", "thr", "ms/frame", "cpu ms", "frames/s", "GFLOP/s",
              "/cpu-s");
  for (const TrackerCost& t : costs) {
    const double gflops = 2.0 * double(frame_macs) / (t.ms * 1e-3) * 1e-9;
    const double per_cpu_s = 2.0 * double(frame_macs) / (t.cpu_ms * 1e-3) * 1e-9;
    std::printf("  %-12s %3s %10.2f %10.2f %9.2f %8.2f %8.2f%s\n", t.backend.c_str(), thr(t.threads).c_str(), t.ms,
                t.cpu_ms, 1e3 / t.ms, gflops, per_cpu_s, t.sum_of_parts ? "  (sum of its rows above)" : "");
    out.line({{"kind", "tracker_frame"}, {"backend", t.backend}, {"device", t.device},
              {"threads", t.threads > 0 ? nlohmann::json(t.threads) : nlohmann::json()},
              {"ms", t.ms}, {"cpu_ms", t.cpu_ms}, {"fps", 1e3 / t.ms}, {"macs", frame_macs},
              {"gflops", gflops}, {"gflops_per_cpu_s", per_cpu_s}, {"sum_of_parts", t.sum_of_parts}, {"repeats", b.repeats}});
  }

  // --- Beside the HaPTIC network of this run ------------------------------------------------
  // Per frame: the tracker's frame on a backend against the network's time per frame on the same
  // backend (a window of 8 frames costs 8 tracker frames and one network window).
  std::printf("\ntracker against the HaPTIC network's time per frame (a window = %d frames):\n", kWindowFrames);
  if (e2e.empty()) {
    std::printf("  fraction not available: the end-to-end part did not run (--skip-e2e)\n");
    out.line({{"kind", "tracker_window_fraction"}, {"available", false}, {"why", "the end-to-end part did not run"}});
    return;
  }
  for (const TrackerCost& t : costs) {
    if (t.backend == "tfjs-tflite" || (t.backend == "cpu" && t.threads == 1 && threads > 1)) continue;
    bool any = false;
    for (const E2eFrameCost& n : e2e) {
      if (n.backend != t.backend) continue;
      any = true;
      const double window_ms = kWindowFrames * n.ms_per_frame, tracker_window_ms = kWindowFrames * t.ms;
      const double share = tracker_window_ms / (tracker_window_ms + window_ms);
      const std::string caveat = n.model == "released" ? "" : "  [" + n.model + " model, not the released size]";
      std::printf("  %-7s network %s %s: %.1f ms/frame (%.0f ms/window, %s over %d frames); tracker %.1f ms/frame "
                  "= %.3f x the network, %.1f %% of detect + network%s\n",
                  t.backend.c_str(), n.model.c_str(), n.weights.c_str(), n.ms_per_frame, window_ms,
                  n.warm ? "warm" : "cold", n.frames, t.ms, t.ms / n.ms_per_frame, 100 * share, caveat.c_str());
      out.line({{"kind", "tracker_window_fraction"}, {"available", true}, {"backend", t.backend},
                {"threads", t.threads > 0 ? nlohmann::json(t.threads) : nlohmann::json()}, {"e2e_model", n.model}, {"e2e_weights", n.weights},
                {"e2e_device", n.device}, {"e2e_ms_per_frame", n.ms_per_frame}, {"e2e_warm", n.warm},
                {"tracker_ms_per_frame", t.ms}, {"tracker_vs_network", t.ms / n.ms_per_frame},
                {"tracker_share", share}});
    }
    if (!any) {
      std::printf("  %-7s fraction not available: the end-to-end part did not run on %s in this run\n",
                  t.backend.c_str(), t.backend.c_str());
      out.line({{"kind", "tracker_window_fraction"}, {"available", false}, {"backend", t.backend},
                {"why", "no end-to-end run on this backend"}});
    }
  }
}

}  // namespace haptic::bench
