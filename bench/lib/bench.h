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
  int images = 4;             // backbone images per kernel matmul (16: one window of 8 frames)
  std::string model = "released";  // or "small": a narrow model with the same structure
  std::string python = "/usr/bin/python3";
  std::string torch_script;   // default: bench/torch_baseline.py of the source tree
  std::string torch_device = "cpu";  // or "cuda": then float16 and bfloat16 baselines too
  hvk::ContextOptions device;
};

// Runs what `o` asks for; prints the tables to stdout and the JSON lines to o.json.
// Returns the process exit status.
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

void run_kernels(const Options& o, Sink& out);
void run_e2e(const Options& o, Sink& out);

// The CPU's fp32 FMA peak over all OpenMP threads, GFLOP/s, measured.
double cpu_fma_peak_gflops();
// "cpu (OpenBLAS 0.3.21 (Cooperlake kernels), 2 threads)"
std::string cpu_device_name();

}  // namespace haptic::bench
