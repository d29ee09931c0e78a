// haptic_bench: kernel microbenchmarks at the released model's shapes, on the chosen Vulkan
// device and on the CPU path (Eigen) in the same run, printing µs, GFLOP/s, the ratio between
// them and the fraction of the device's FMA peak. `--json FILE` also writes one JSON object per
// line. Needs only Vulkan and Eigen (no OpenCV), so it builds on a bare GPU machine.
#include "kernels/embedded.h"
#include "model/io/array.h"
#include "model/ops/device.h"
#include "model/ref/ops_ref.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

using namespace haptic;
using Clock = std::chrono::steady_clock;

namespace {

struct Options {
  int repeats = 3;
  bool quick = false;
  std::string json;
  std::string filter;
};

std::vector<float> rnd(size_t n, uint32_t seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<float> d(-1.f, 1.f);
  std::vector<float> v(n);
  for (auto& x : v) x = d(g);
  return v;
}

double seconds_of(const std::function<void()>& f, int repeats) {
  f();  // warm-up: pipeline creation, first-touch of memory
  double best = 1e30;
  for (int i = 0; i < repeats; ++i) {
    auto t0 = Clock::now();
    f();
    best = std::min(best, std::chrono::duration<double>(Clock::now() - t0).count());
  }
  return best;
}

struct Row {
  std::string op, shape;
  double flops = 0, bytes = 0, vk_s = 0, cpu_s = 0;
};

double fma_peak(ops::Device& d) {
  struct Push { uint32_t iters; float seed; } push{4096, 0.5f};
  const uint32_t local = 64, groups = 1024;
  auto out = d.arena().alloc(size_t(local) * groups * 4);
  const auto& p = d.pipes().get("fma_peak", kernels::get("fma_peak").code(), 1, sizeof(Push),
                                std::vector<uint32_t>{local});
  double s = seconds_of([&] {
    d.rec().begin();
    d.rec().dispatch(p, {hvk::out(out)}, &push, sizeof(push), groups);
    d.rec().submit();
  }, 3);
  double flops = double(local) * groups * push.iters * 8 * 4 * 2;
  return flops / s * 1e-9;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--quick") o.quick = true;
    else if (a == "--json" && i + 1 < argc) o.json = argv[++i];
    else if (a == "--repeats" && i + 1 < argc) o.repeats = std::stoi(argv[++i]);
    else if (a == "--filter" && i + 1 < argc) o.filter = argv[++i];
    else if (a == "--help" || a == "-h") {
      std::printf("usage: haptic_bench [--quick] [--repeats N] [--filter OP] [--json FILE]\n"
                  "Kernel microbenchmarks, Vulkan device vs CPU path (Eigen), same shapes.\n"
                  "The device is chosen as for haptic (HAPTIC_VK_DEVICE overrides).\n");
      return 0;
    } else {
      std::fprintf(stderr, "haptic_bench: unknown argument '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  try {
    ops::Device d;
    const std::string dev = d.ctx().info().name;
    const double peak = fma_peak(d);
    std::printf("device: %s (%s)\nFMA peak shader: %.1f GFLOP/s\n", dev.c_str(),
                d.ctx().info().type.c_str(), peak);
    std::vector<Row> rows;

    struct Mm { int M, N, K; bool gelu, res, f16; const char* what; };
    std::vector<Mm> mms = {
        {192, 3840, 1280, false, false, false, "vit qkv"},
        {192, 1280, 1280, false, true, false, "vit proj"},
        {192, 5120, 1280, true, false, false, "vit fc1+gelu"},
        {192, 1280, 5120, false, true, false, "vit fc2"},
        {192, 5120, 1280, true, false, true, "vit fc1 f16w"},
        {1536, 1024, 1280, false, false, false, "dec to_kv"},
        {8, 1024, 1024, true, false, false, "dec ff1"},
    };
    if (o.quick) mms.resize(2);
    for (const Mm& m : mms) {
      if (!o.filter.empty() && o.filter != "matmul") break;
      d.arena().reset();
      auto X = rnd(size_t(m.M) * m.K, 1), W = rnd(size_t(m.N) * m.K, 2), b = rnd(m.N, 3);
      std::vector<float> Y(size_t(m.M) * m.N), R = rnd(Y.size(), 4);
      ops::Linear l;
      l.x = d.upload(X);
      if (m.f16) {
        std::vector<uint16_t> h(W.size() + (W.size() & 1));
        for (size_t i = 0; i < W.size(); ++i) h[i] = float_to_half(W[i]);
        l.w = d.upload_bytes(h.data(), h.size() * 2);
        l.w_f16 = true;
      } else {
        l.w = d.upload(W);
      }
      l.b = d.upload(b);
      if (m.res) l.r = d.upload(R);
      l.y = d.zeros(Y.size());
      l.M = m.M; l.N = m.N; l.K = m.K;
      l.act = m.gelu ? ref::Act::Gelu : ref::Act::None;
      Row r;
      r.op = std::string("matmul ") + m.what;
      r.shape = std::to_string(m.M) + "x" + std::to_string(m.N) + "x" + std::to_string(m.K);
      r.flops = 2.0 * m.M * m.N * m.K;
      r.vk_s = seconds_of([&] { d.rec().begin(); ops::linear(d.gpu(), l); d.rec().submit(); }, o.repeats);
      r.cpu_s = seconds_of([&] {
        ref::linear(X.data(), W.data(), b.data(), Y.data(), m.M, m.N, m.K, l.act,
                    m.res ? R.data() : nullptr);
      }, o.repeats);
      rows.push_back(r);
    }

    struct At { int batch, heads, Lq, Lk, dh; const char* what; };
    std::vector<At> ats = {{16, 16, 192, 192, 80, "vit 16 images"},
                           {8, 8, 1, 192, 64, "dec cross"},
                           {1, 8, 8, 8, 64, "dec cross-view"}};
    if (o.quick) ats.resize(1);
    for (const At& a : ats) {
      if (!o.filter.empty() && o.filter != "attention") break;
      d.arena().reset();
      const int inner = a.heads * a.dh;
      auto q = rnd(size_t(a.batch) * a.Lq * inner, 5), kv = rnd(size_t(a.batch) * a.Lk * inner * 2, 6);
      std::vector<float> out(size_t(a.batch) * a.Lq * inner);
      ops::Attention at;
      at.q = d.upload(q);
      at.k = d.upload(kv); at.ldk = 2 * inner;
      at.v = at.k; at.v_off = inner; at.ldv = 2 * inner;
      at.o = d.zeros(out.size());
      at.batch = a.batch; at.heads = a.heads; at.Lq = a.Lq; at.Lk = a.Lk; at.dh = a.dh;
      at.scale = 1.f / std::sqrt(float(a.dh));
      Row r;
      r.op = std::string("attention ") + a.what;
      r.shape = std::to_string(a.batch) + "x" + std::to_string(a.heads) + "h " + std::to_string(a.Lq) +
                "q " + std::to_string(a.Lk) + "k d" + std::to_string(a.dh);
      r.flops = 4.0 * a.batch * a.heads * a.Lq * a.Lk * a.dh;
      r.vk_s = seconds_of([&] { d.rec().begin(); ops::attention(d.gpu(), at); d.rec().submit(); }, o.repeats);
      r.cpu_s = seconds_of([&] {
        ref::attention(q.data(), inner, kv.data(), 2 * inner, kv.data() + inner, 2 * inner,
                       out.data(), inner, a.batch, a.heads, a.Lq, a.Lk, a.dh, at.scale);
      }, o.repeats);
      rows.push_back(r);
    }

    if (o.filter.empty() || o.filter == "layernorm") {
      d.arena().reset();
      const int n = o.quick ? 192 : 3072, c = 1280;
      auto x = rnd(size_t(n) * c, 7), g = rnd(c, 8), b = rnd(c, 9);
      std::vector<float> y(x.size());
      auto sx = d.upload(x), sg = d.upload(g), sb = d.upload(b), sy = d.zeros(y.size());
      Row r;
      r.op = "layernorm vit";
      r.shape = std::to_string(n) + "x" + std::to_string(c);
      r.bytes = 2.0 * x.size() * 4;
      r.vk_s = seconds_of([&] { d.rec().begin(); ops::layernorm(d.gpu(), sx, sg, sb, sy, n, c, 1e-6f); d.rec().submit(); }, o.repeats);
      r.cpu_s = seconds_of([&] { ref::layernorm(x.data(), g.data(), b.data(), y.data(), n, c, 1e-6f); }, o.repeats);
      rows.push_back(r);
    }

    std::printf("\n%-26s %-22s %12s %10s %12s %10s %8s %8s\n", "op", "shape", "vulkan us",
                "GFLOP/s", "cpu us", "GFLOP/s", "vk/cpu", "%peak");
    std::ofstream js;
    if (!o.json.empty()) js.open(o.json);
    for (const Row& r : rows) {
      double vk_rate = r.flops ? r.flops / r.vk_s * 1e-9 : r.bytes / r.vk_s * 1e-9;
      double cpu_rate = r.flops ? r.flops / r.cpu_s * 1e-9 : r.bytes / r.cpu_s * 1e-9;
      std::printf("%-26s %-22s %12.1f %10.2f %12.1f %10.2f %8.3f %8.1f%s\n", r.op.c_str(),
                  r.shape.c_str(), r.vk_s * 1e6, vk_rate, r.cpu_s * 1e6, cpu_rate,
                  r.cpu_s / r.vk_s, r.flops ? 100 * vk_rate / peak : 0.0, r.flops ? "" : "  (GB/s)");
      if (js) {
        nlohmann::json j = {{"kind", "kernel"}, {"op", r.op}, {"shape", r.shape}, {"device", dev},
                            {"backend", "vulkan"}, {"us", r.vk_s * 1e6},
                            {r.flops ? "gflops" : "gbps", vk_rate}, {"device_peak_gflops", peak}};
        js << j.dump() << "\n";
        j["backend"] = "cpu";
        j["device"] = "cpu (Eigen)";
        j["us"] = r.cpu_s * 1e6;
        j[r.flops ? "gflops" : "gbps"] = cpu_rate;
        j.erase("device_peak_gflops");
        js << j.dump() << "\n";
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "haptic_bench: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
