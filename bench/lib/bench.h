#pragma once
// `haptic bench` and bench/haptic_bench: kernels at the released model's shapes and the
// released-size model end to end, on the Vulkan device and on the CPU path in the same run,
// against the device's FMA peak and against PyTorch (bench/torch_baseline.py). Needs only
// Vulkan and the CPU path (no OpenCV), so it builds on a bare GPU machine.
#include "engine/context.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace haptic::bench {

struct Options {
  int repeats = 3;            // timed runs per kernel after one warm-up; the median is reported
  bool quick = false;         // a few kernels at one image's shapes, a small model end to end
  std::string json;           // also write the JSON lines here
  std::string filter;         // only kernels whose op contains this
  bool kernels = true, e2e = true;
  bool cpu_e2e = true, vulkan_e2e = true, torch = true;
  bool vulkan_e2e_on_cpu_device = false;  // the released model on lavapipe takes many minutes
  int e2e_windows = 2;        // windows in the sequence, after the single cold window
  // Cost linear in frames: N windows (8·N frames) against 8·N windows, warm, on each backend
  // (the small model on CPUs, where the released one would take most of an hour); 0 skips.
  int linearity_windows = 8;
  bool detector = true;        // the MediaPipe Hands models (detector_bench.cpp), when found
  std::string detector_models;  // their folder (--detector-models); empty: HAPTIC_MODELS, cache
  int images = 4;             // backbone images per kernel matmul (16: one window of 8 frames)
  std::string model = "released";  // or "small": a narrow model with the same structure
  std::string python = "/usr/bin/python3";
  std::string torch_script;   // default: bench/torch_baseline.py of the source tree
  std::string torch_device = "cpu";  // or "cuda": then float16 and bfloat16 baselines too
  hvk::ContextOptions device;
};

// Runs what `o` asks for; prints the tables to stdout and the JSON lines to o.json.
// Returns the process exit status: 3 when a kernel row ran above its device's peak.
int run(const Options& o);

// One place that both prints and records a JSON line.
class Sink {
 public:
  explicit Sink(const std::string& path);
  void line(const nlohmann::json& j);
 private:
  std::ofstream f_;
};

// Median seconds of `repeats` runs after one warm-up run.
double median_seconds(const std::function<void()>& f, int repeats);

// The same with the process's CPU time (all its threads, CLOCK_PROCESS_CPUTIME_ID) of each run
// beside the wall time: on a shared machine the wall time grows with other people's load, the
// CPU time much less; CPU / wall also says how many threads were busy. Each median on its own.
struct WallCpu {
  double wall_s = 0, cpu_s = 0;
};
WallCpu median_wall_cpu(const std::function<void()>& f, int repeats);

// What the end-to-end part measured per backend, for rows that compare against it (the
// detector's fraction of a window): the warm sequence's time per frame where one ran, else
// the single cold window's.
struct E2eFrameCost {
  std::string backend, weights, model, device;  // "cpu" / "vulkan", "f32" / "f16", ...
  int frames = 0;                               // frames the time is over
  bool warm = false;                            // the sequence after the first window
  double ms_per_frame = 0;
};
using E2eCosts = std::vector<E2eFrameCost>;

// Returns how many rows ran above 100 % of their device's peak (each printed with FAIL).
int run_kernels(const Options& o, Sink& out);
E2eCosts run_e2e(const Options& o, Sink& out);
// `e2e`: what run_e2e measured in this run (empty when it did not run).
void run_detector(const Options& o, Sink& out, const E2eCosts& e2e);

// HaPTIC's window: the released model runs on windows of this many frames.
inline constexpr int kWindowFrames = 8;

// "cpu (OpenBLAS 0.3.21 (Cooperlake kernels), 2 threads)"
std::string cpu_device_name();

}  // namespace haptic::bench
