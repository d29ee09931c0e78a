#include "bench/lib/bench.h"

#include "model/ref/gemm.h"
#include "model/ref/isa/ref_kernels.h"

#include <Eigen/Core>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <vector>

namespace haptic::bench {

Sink::Sink(const std::string& path) {
  if (path.empty()) return;
  f_.open(path);
  if (!f_) throw std::runtime_error("--json " + path + ": cannot open for writing");
}

void Sink::line(const nlohmann::json& j) {
  if (f_.is_open()) f_ << j.dump() << "\n" << std::flush;
}

double median_seconds(const std::function<void()>& f, int repeats) {
  f();  // warm-up: pipeline creation, first touch of memory
  std::vector<double> t;
  for (int i = 0; i < std::max(repeats, 1); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

WallCpu median_wall_cpu(const std::function<void()>& f, int repeats) {
  auto cpu_now = [] {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + double(ts.tv_nsec) * 1e-9;
  };
  f();  // warm-up
  std::vector<double> wall, cpu;
  for (int i = 0; i < std::max(repeats, 1); ++i) {
    const double c0 = cpu_now();
    const auto t0 = std::chrono::steady_clock::now();
    f();
    wall.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    cpu.push_back(cpu_now() - c0);
  }
  std::sort(wall.begin(), wall.end());
  std::sort(cpu.begin(), cpu.end());
  return {wall[wall.size() / 2], cpu[cpu.size() / 2]};
}

// On the packets of the CPU kernels' level in use (model/ref/cpu_isa.h), as the CPU path runs.
double cpu_fma_peak_gflops() { return ref::ref_kernels().fma_peak_gflops(); }

std::string cpu_device_name() { return "cpu (" + ref::gemm_description() + ")"; }

int run(const Options& o) {
  Sink out(o.json);
  if (o.kernels) run_kernels(o, out);
  E2eCosts e2e;
  if (o.e2e) e2e = run_e2e(o, out);
  if (o.detector) run_detector(o, out, e2e);
  return 0;
}

}  // namespace haptic::bench
