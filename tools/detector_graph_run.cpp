// detector_graph_run MODEL.tflite IN.npy OUT.npz [--backend cpu|cpu-plain|vulkan] [--repeat R]
// Runs one detector graph on a batch of images, for the tests that compare it with the
// independent TFLite runner (tests/py/test_detector_models.py). IN.npy is float32
// (N, H, W, C) NHWC as the model's input expects, for any N; OUT.npz holds each graph output
// under its tensor name ("Identity", "Identity_1", ...) with the batch first. With --repeat R
// it times R runs after one warm-up and prints {"ms": [...], "median_ms": m, "cpu_ms": [...],
// "median_cpu_ms": c} on stdout (cpu: the process's CPU time, all threads, which on a shared
// machine leaves out the time other processes held the cores); with
// --profile it prints each operator type's best time over those runs too (vulkan: the device's
// timestamps per dispatch).
// --backend vulkan runs on the Vulkan device HAPTIC_VK_DEVICE picks (else the first by type);
// a run is the whole batch in one command buffer, host transfers of input and outputs included.
#include "model/detector/graph_cpu.h"
#include "model/detector/graph_vk.h"
#include "model/io/npz.h"
#include "model/io/tflite.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

using namespace haptic;

namespace {

// One batch of the graph on some backend.
struct Backend {
  virtual ~Backend() = default;
  virtual void run(const float* input) = 0;
  virtual int output_count() const = 0;
  virtual std::vector<int> output_dims(int k) const = 0;
  virtual std::span<const float> output(int k) = 0;
  // Per-step ms of one run and each step's label, where the backend can time its steps.
  virtual bool profile(const float*, std::vector<double>*, std::vector<std::string>*) { return false; }
};

struct CpuBackend : Backend {
  detector::GraphCpu g;
  CpuBackend(const tflite::Model& m, int batch, detector::CpuPath p) : g(m, batch, p) {}
  void run(const float* input) override { g.run(input); }
  int output_count() const override { return g.output_count(); }
  std::vector<int> output_dims(int k) const override { return g.output_dims(k); }
  std::span<const float> output(int k) override { return g.output(k); }
  bool profile(const float* input, std::vector<double>* ms, std::vector<std::string>* labels) override {
    g.run(input, -1, ms);
    labels->clear();
    for (const auto& s : g.plan().steps) {
      std::string l = tflite::op_name(s.type);
      if (s.type == tflite::OpType::Conv2D || s.type == tflite::OpType::DepthwiseConv2D)
        l += " " + std::to_string(s.win.kh) + "x" + std::to_string(s.win.kw);
      labels->push_back(l);
    }
    return true;
  }
};

struct VulkanBackend : Backend {
  ops::Device dev;
  detector::GraphVk g;
  VulkanBackend(const tflite::Model& m, int batch) : g(m, dev, batch) {}
  void run(const float* input) override { g.run(input); }
  int output_count() const override { return g.output_count(); }
  std::vector<int> output_dims(int k) const override { return g.output_dims(k); }
  std::span<const float> output(int k) override { return g.output(k); }
  bool profile(const float* input, std::vector<double>* ms, std::vector<std::string>* labels) override {
    if (!dev.ctx().info().timestamps) return false;
    dev.rec().set_profiling(true);
    g.run(input);
    dev.rec().set_profiling(false);
    ms->clear();
    labels->clear();
    for (const auto& t : dev.rec().timings()) ms->push_back(t.us / 1000), labels->push_back(t.label);
    return true;
  }
};

const std::vector<std::string> kBackends = {"cpu", "cpu-plain", "vulkan"};

// The one place a backend is chosen by name.
std::unique_ptr<Backend> make_backend(const std::string& name, const tflite::Model& m, int batch) {
  if (name == "cpu") return std::make_unique<CpuBackend>(m, batch, detector::CpuPath::Fast);
  if (name == "cpu-plain") return std::make_unique<CpuBackend>(m, batch, detector::CpuPath::Plain);
  if (name == "vulkan") return std::make_unique<VulkanBackend>(m, batch);
  throw InputError("--backend " + name + ": expected one of cpu, cpu-plain, vulkan");
}

double cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

Array read_npy(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": cannot open");
  const std::vector<char> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  return read_npy_bytes(bytes.data(), bytes.size(), path);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("Run a detector TFLite graph on a batch of NHWC float32 images");
  std::string model_path, in_path, out_path, backend = "cpu";
  int repeat = 0;
  bool profile = false;
  app.add_option("model", model_path, "the .tflite file")->required();
  app.add_option("input", in_path, "float32 (N,H,W,C) .npy")->required();
  app.add_option("output", out_path, "the .npz to write")->required();
  app.add_option("--backend", backend, "cpu (fast path), cpu-plain (the reference loops) or vulkan")
      ->check(CLI::IsMember(kBackends));
  app.add_option("--repeat", repeat, "time this many runs after a warm-up")->check(CLI::NonNegativeNumber);
  app.add_flag("--profile", profile, "with --repeat: the best time of each operator type");
  CLI11_PARSE(app, argc, argv);
  try {
    const tflite::Model m = tflite::read_tflite(model_path);
    const Array x = read_npy(in_path);
    const auto& in = m.tensor(m.inputs.at(0)).shape;
    if (x.shape.size() != 4 || x.shape[1] != in[1] || x.shape[2] != in[2] || x.shape[3] != in[3] ||
        x.shape[0] < 1)
      throw InputError(in_path + ": shape " + x.shape_str() + ", expected (N, " + std::to_string(in[1]) +
                       ", " + std::to_string(in[2]) + ", " + std::to_string(in[3]) + ") for " + model_path);
    const std::vector<float> xv = x.to_f32();
    auto b = make_backend(backend, m, int(x.shape[0]));
    b->run(xv.data());
    if (repeat > 0) {
      std::vector<double> ms, cpu;
      for (int r = 0; r < repeat; ++r) {
        const double c0 = cpu_ms();
        const auto t0 = std::chrono::steady_clock::now();
        b->run(xv.data());
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        cpu.push_back(cpu_ms() - c0);
      }
      auto list = [](const std::vector<double>& v) {
        std::string l;
        for (double x : v) l += (l.empty() ? "" : ", ") + std::to_string(x);
        return l;
      };
      auto median = [](std::vector<double> v) {
        std::sort(v.begin(), v.end());
        return v[v.size() / 2];
      };
      std::printf("{\"ms\": [%s], \"median_ms\": %f, \"cpu_ms\": [%s], \"median_cpu_ms\": %f}\n",
                  list(ms).c_str(), median(ms), list(cpu).c_str(), median(cpu));
      std::vector<double> step, best;
      std::vector<std::string> labels;
      for (int r = 0; profile && r < repeat && b->profile(xv.data(), &step, &labels); ++r) {
        if (best.empty()) best.assign(step.size(), 1e30);
        for (size_t k = 0; k < step.size(); ++k) best[k] = std::min(best[k], step[k]);
      }
      std::map<std::string, double> per_type;
      for (size_t k = 0; k < best.size(); ++k) per_type[labels[k]] += best[k];
      for (const auto& [l, v] : per_type) std::printf("  %-24s %8.3f ms\n", l.c_str(), v);
    }
    ArrayMap out;
    for (int k = 0; k < b->output_count(); ++k) {
      const auto d = b->output_dims(k);
      const auto v = b->output(k);
      out[m.tensor(m.outputs[size_t(k)]).name] =
          Array::f32(std::vector<int64_t>(d.begin(), d.end()), std::vector<float>(v.begin(), v.end()));
    }
    write_npz(out_path, out, false);
    // With the validation layer on (HAPTIC_VK_VALIDATE=1, as the tests run it) any message fails.
    if (backend == "vulkan" && hvk::validation_message_count() != 0) {
      std::fprintf(stderr, "detector_graph_run: %llu Vulkan validation message(s)\n",
                   static_cast<unsigned long long>(hvk::validation_message_count()));
      return 1;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "detector_graph_run: %s\n", e.what());
    return 1;
  }
  return 0;
}
