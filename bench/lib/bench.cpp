#include "bench/lib/bench.h"

#include "model/ref/gemm.h"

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

// The widest FMA packet this build targets, through Eigen's packet layer (which the CPU path's
// GEMM runs on): one loop serves AVX-512, AVX2+FMA and scalar builds.
using Packet = Eigen::internal::packet_traits<float>::type;
constexpr int kLanes = Eigen::internal::unpacket_traits<Packet>::size;

double cpu_fma_peak_gflops() {
  // Independent FMA chains per thread, enough to cover the FMA latency on two pipes.
  constexpr int kChains = 12;
  const long iters = 160'000'000;  // ~0.1 s per thread at full speed
  double best = 0;
  for (int rep = 0; rep < 5; ++rep) {  // best of five: the machine may be shared
    const auto t0 = std::chrono::steady_clock::now();
    int threads = 1;
    float sink = 0;
#pragma omp parallel reduction(+ : sink)
    {
#pragma omp single
      threads = omp_get_num_threads();
      namespace ei = Eigen::internal;
      Packet acc[kChains];
      for (int i = 0; i < kChains; ++i) acc[i] = ei::pset1<Packet>(float(i) * 1e-3f);
      const Packet a = ei::pset1<Packet>(0.999999f), b = ei::pset1<Packet>(1e-7f);
      for (long k = 0; k < iters / 16; ++k)
        for (int i = 0; i < kChains; ++i) acc[i] = ei::pmadd(acc[i], a, b);
      for (int i = 1; i < kChains; ++i) acc[0] = ei::padd(acc[0], acc[i]);
      sink += ei::pfirst(acc[0]);
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (sink == 12345.f) std::printf(" ");  // keeps the loop observable
    best = std::max(best, double(threads) * (iters / 16) * kChains * kLanes * 2 / s * 1e-9);
  }
  return best;
}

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
