// The released-size model end to end with random weights: one cold window of 8 frames, then a
// sequence of windows, on each backend, against PyTorch running the same configuration with the
// same threads (bench/torch_baseline.py, a subprocess of this run).
#include "bench/lib/bench.h"
#include "model/io/random_weights.h"
#include "model/network.h"

#include <malloc.h>
#include <omp.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <numeric>
#include <random>
#include <sstream>

#ifndef HAPTIC_SOURCE_DIR
#define HAPTIC_SOURCE_DIR "."
#endif

namespace haptic::bench {

namespace {

constexpr int kFrames = kWindowFrames;  // the window the released model was trained with

ModelConfig bench_config(const std::string& name) {
  ModelConfig c;  // the released ViT-H + decoder sizes
  if (name == "small") {
    // Same structure and image size, narrow: for quick runs and the frame-linearity check.
    c.vit.embed_dim = 256; c.vit.depth = 4; c.vit.num_heads = 4; c.vit.mlp_dim = 1024;
    c.dec.dim = 256; c.dec.depth = 2; c.dec.heads = 4; c.dec.dim_head = 64; c.dec.mlp_dim = 256;
    c.dec.context_dim = 256;
  } else if (name != "released") {
    throw InputError("--model: '" + name + "' (expected released or small)");
  }
  c.validate();
  return c;
}

double mb(double bytes) { return bytes / (1024.0 * 1024.0); }

// Peak resident set since the last reset, MB (VmHWM); ru_maxrss where /proc is unavailable.
double peak_rss_mb() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

// Forget the peak so far (Linux: clear_refs 5), so a run's peak excludes building the weights.
bool reset_peak_rss() {
  std::ofstream f("/proc/self/clear_refs");
  f << "5";
  f.flush();
  return bool(f);
}

double weight_bytes(const Weights& w) {
  double b = 0;
  for (const auto& [k, a] : w.tensors) b += double(a.numel()) * 4;
  return b;
}

WindowInput window_input(const ModelConfig& c, uint32_t seed) {
  WindowInput in;
  in.B = 1;
  in.T = kFrames;
  const size_t n = size_t(in.B) * in.T * 3 * c.image_size * c.image_size;
  std::mt19937 g(seed);
  std::normal_distribution<float> d(0.f, 1.f);
  in.img.resize(n);
  in.orig_img.resize(n);
  for (auto& x : in.img) x = d(g);
  for (auto& x : in.orig_img) x = d(g);
  return in;
}

struct Timing {
  double first_s = 0, seq_s = 0;  // one cold window; the sequence after it
};

Timing time_windows(Network& net, const WindowInput& in, int windows) {
  Timing t;
  auto t0 = std::chrono::steady_clock::now();
  net.run(in, false);
  t.first_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < windows; ++i) net.run(in, false);
  t.seq_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return t;
}

// frames -> fps from bench/torch_baseline.py, on o.torch_device in `dtype`
std::map<int, double> run_torch(const Options& o, const ModelConfig& c, int threads, const std::string& dtype) {
  std::map<int, double> fps;
  const std::string script =
      o.torch_script.empty() ? std::string(HAPTIC_SOURCE_DIR) + "/bench/torch_baseline.py" : o.torch_script;
  nlohmann::json cj = c;
  std::string cfg = cj.dump();
  // The JSON goes in single quotes; it holds none.
  // PyTorch frees its large activations back to the kernel after every op, and a first touch
  // of a fresh 4 KiB page costs ~10 µs here: with glibc's default malloc, half of its time
  // went to page faults (an MLP at ViT-H shapes: 151 GFLOP/s, 313 with these tunables). Its
  // best set-up keeps freed memory in the heap and backs it with huge pages.
  const std::string cmd = "OMP_WAIT_POLICY=PASSIVE GLIBC_TUNABLES=glibc.malloc.hugetlb=1:"
                          "glibc.malloc.mmap_threshold=4294967296:glibc.malloc.trim_threshold=4294967296 '" +
                          o.python + "' '" + script + "' --config '" +
                          cfg + "' --threads " + std::to_string(threads) + " --windows " +
                          std::to_string(o.e2e_windows) + " --frames " + std::to_string(kFrames) +
                          " --device '" + o.torch_device + "' --dtype " + dtype;
  std::printf("torch baseline: %s %s --threads %d --windows %d --device %s --dtype %s\n", o.python.c_str(),
              script.c_str(), threads, o.e2e_windows, o.torch_device.c_str(), dtype.c_str());
  std::fflush(stdout);
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) throw std::runtime_error("cannot start " + o.python);
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p)) {
    try {
      const auto j = nlohmann::json::parse(buf);
      if (j.value("kind", "") == "torch") {
        fps[j.at("frames").get<int>()] = j.at("fps").get<double>();
        std::printf("  torch %s %s %s: %d frames in %.2f s, %.3f frames/s, peak RSS %.0f MB\n",
                    j.value("torch", "?").c_str(), o.torch_device.c_str(), dtype.c_str(), j.at("frames").get<int>(),
                    j.at("seconds").get<double>(), j.at("fps").get<double>(),
                    j.value("peak_rss_mb", 0.0));
      }
    } catch (const nlohmann::json::exception&) {
      std::printf("  torch: %s", buf);
    }
  }
  const int rc = pclose(p);
  if (rc != 0) std::printf("  torch baseline exited with status %d; no torch ratios\n", rc);
  return fps;
}

struct E2e {
  const Options& o;
  Sink& out;
  ModelConfig c;
  std::map<std::string, std::map<int, double>> torch;  // dtype -> frames -> fps
  std::string model_name;
  E2eCosts costs;  // per backend run, for the detector's fraction of a window

  void report(const std::string& device, const char* backend, const char* weights, int frames,
              double s, double rss, double wmb, const Network::DeviceMemory& dm) {
    const double fps = frames / s;
    const double dev_mb = mb(double(dm.weights + dm.activations));
    nlohmann::json j = {{"kind", "e2e"}, {"device", device}, {"backend", backend},
                        {"weights", weights}, {"frames", frames}, {"fps", fps},
                        {"torch_fps", nullptr}, {"peak_rss_mb", rss},
                        {"device_mem_mb", dev_mb}, {"device_weights_mb", mb(double(dm.weights))},
                        {"device_reserved_mb", mb(double(dm.reserved))}, {"weights_mb", wmb},
                        {"model", model_name}, {"seconds", s}, {"threads", omp_get_max_threads()}};
    std::string vs = "";
    // fp16 weights against torch in float16 where it ran (on a GPU), else against float32.
    auto base = torch.find(std::string(weights) == "f16" ? "float16" : "float32");
    if (base == torch.end()) base = torch.find("float32");
    if (base != torch.end())
      if (const auto it = base->second.find(frames); it != base->second.end()) {
        j["torch_fps"] = it->second;
        j["torch_dtype"] = base->first;
        j["vs_torch"] = fps / it->second;
        vs = "  " + std::to_string(fps / it->second).substr(0, 5) + "x torch";
      }
    std::printf("  %-7s %-4s %4d frames %9.2f s %8.3f frames/s  peak RSS %7.0f MB  device %7.0f MB "
                "(weights %.0f, held %.0f)%s\n",
                backend, weights, frames, s, fps, rss, dev_mb, mb(double(dm.weights)),
                mb(double(dm.reserved)), vs.c_str());
    std::fflush(stdout);
    out.line(j);
  }

  void backend(Backend b, bool f16) {
    NetworkOptions no;
    no.backend = b;
    no.device = o.device;
    no.f16_weights = f16;
    std::unique_ptr<Network> net;
    double wmb = 0;
    {
      const Weights w = random_weights(c, 1);
      wmb = mb(weight_bytes(w)) / (f16 ? 2 : 1);
      net = make_network(w, no);
    }  // the file-side weights go; the network keeps its own copy
    malloc_trim(0);  // hand the freed heap back, so the run's resident set is the network's
    const bool reset = reset_peak_rss();
    const WindowInput in = window_input(c, 2);
    std::printf("%s on %s (%s weights %.0f MB)%s\n", backend_name(b), net->device_name().c_str(),
                f16 ? "f16" : "f32", wmb, reset ? "" : " [peak RSS includes building the weights]");
    std::fflush(stdout);
    const Timing t = time_windows(*net, in, o.e2e_windows);
    const double rss = peak_rss_mb();
    const Network::DeviceMemory dev = net->device_memory();
    const char* wt = f16 ? "f16" : "f32";
    report(net->device_name(), backend_name(b), wt, kFrames, t.first_s, rss, wmb, dev);
    if (o.e2e_windows > 0)
      report(net->device_name(), backend_name(b), wt, kFrames * o.e2e_windows, t.seq_s, rss, wmb, dev);
    const bool warm = o.e2e_windows > 0;
    const int frames = warm ? kFrames * o.e2e_windows : kFrames;
    costs.push_back({backend_name(b), wt, model_name, net->device_name(), frames, warm,
                     (warm ? t.seq_s : t.first_s) * 1e3 / frames});
  }

  // Windows are independent, so 8·N windows should cost 8× N windows; a cost that grows with
  // the sequence (arenas, caches, timings kept per dispatch) shows up as a ratio above 1.
  void linearity(Backend b, bool cpu_like) {
    const int n = o.linearity_windows;
    if (n <= 0) return;
    const std::string model = cpu_like ? "small" : model_name;
    const ModelConfig lc = bench_config(model);
    NetworkOptions no;
    no.backend = b;
    no.device = o.device;
    no.f16_weights = b == Backend::Vulkan;
    std::unique_ptr<Network> net = make_network(random_weights(lc, 1), no);
    const WindowInput in = window_input(lc, 3);
    net->run(in, false);  // pipelines, arenas and caches warm
    auto time = [&](int windows) {
      std::vector<double> each;
      for (int i = 0; i < windows; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        net->run(in, false);
        each.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      }
      return each;
    };
    auto sum = [](auto b, auto e) { return std::accumulate(b, e, 0.0); };
    const std::vector<double> s1 = time(n), s8 = time(8 * n);
    const double short_s = sum(s1.begin(), s1.end()), long_s = sum(s8.begin(), s8.end());
    const double ratio = long_s / (8 * short_s);
    // A cost that grows with the sequence makes its last windows slower than its first; a
    // shared machine's noise does not trend.
    const double first_s = sum(s8.begin(), s8.begin() + n), last_s = sum(s8.end() - n, s8.end());
    std::printf("  linearity %-7s %s model: %d frames %.2f s, %d frames %.2f s = %.3f x 8 x the shorter%s; "
                "its first and last %d windows %.2f s and %.2f s\n",
                backend_name(b), model.c_str(), n * kFrames, short_s, 8 * n * kFrames, long_s, ratio,
                std::abs(ratio - 1) <= 0.1 ? " (within 10 %)" : " (outside 10 %)", n, first_s, last_s);
    std::fflush(stdout);
    out.line({{"kind", "linearity"}, {"device", net->device_name()}, {"backend", backend_name(b)},
              {"model", model}, {"frames_short", n * kFrames}, {"seconds_short", short_s},
              {"frames_long", 8 * n * kFrames}, {"seconds_long", long_s}, {"ratio", ratio},
              {"long_first_windows_s", first_s}, {"long_last_windows_s", last_s}});
  }
};

}  // namespace

E2eCosts run_e2e(const Options& o, Sink& out) {
  E2e e{o, out, bench_config(o.quick ? "small" : o.model), {}, o.quick ? "small" : o.model, {}};
  std::printf("\nend to end: %s model (ViT %d x %d, decoder %d x %d), windows of %d frames, "
              "1 cold window then %d\n", e.model_name.c_str(), e.c.vit.depth, e.c.vit.embed_dim,
              e.c.dec.depth, e.c.dec.dim, kFrames, o.e2e_windows);
  // Half precision only where torch has it fast (CUDA); on a CPU the float32 run is the baseline.
  if (o.torch)
    for (const char* dt : {"float32", "float16", "bfloat16"})
      if (std::string(dt) == "float32" || o.torch_device != "cpu")
        e.torch[dt] = run_torch(o, e.c, omp_get_max_threads(), dt);
  if (o.cpu_e2e) e.backend(Backend::Cpu, false);
  if (o.cpu_e2e) e.linearity(Backend::Cpu, true);
  if (!o.vulkan_e2e) return e.costs;
  const auto devs = hvk::Context::list_devices();
  const uint32_t chosen = hvk::Context::choose_device(devs, o.device);
  const auto it = std::find_if(devs.begin(), devs.end(), [&](const auto& d) { return d.index == chosen; });
  if (it == devs.end()) throw std::runtime_error("no Vulkan device " + std::to_string(chosen));
  const auto& info = *it;
  const bool cpu_device = info.type == "cpu";
  e.linearity(Backend::Vulkan, cpu_device);
  if (cpu_device && e.model_name == "released" && !o.vulkan_e2e_on_cpu_device) {
    std::printf("vulkan end to end skipped: %s is a CPU device, where a released-size window "
                "takes many minutes (--vulkan-e2e-on-cpu-device runs it)\n", info.name.c_str());
    return e.costs;
  }
  // fp32 weights only where the device holds them with room for the activations.
  const double f32_bytes = [&] {
    double b = 0;
    for (const auto& s : expected_tensors(e.c)) {
      double n = 4;
      for (auto d : s.shape) n *= double(d);
      b += n;
    }
    return b;
  }();
  if (double(info.device_local_bytes ? info.device_local_bytes : info.host_bytes) > 1.3 * f32_bytes)
    e.backend(Backend::Vulkan, false);
  else
    std::printf("vulkan f32 weights skipped: %.0f MB of weights, the device heap has %.0f MB\n",
                mb(f32_bytes), mb(double(info.device_local_bytes ? info.device_local_bytes : info.host_bytes)));
  e.backend(Backend::Vulkan, true);
  return e.costs;
}

}  // namespace haptic::bench
