// Kernels at the released model's shapes on the Vulkan device and on the CPU path, in the
// same run, with the device's FMA peak so each rate reads as a fraction of what it can do.
#include "bench/lib/bench.h"
#include "kernels/embedded.h"
#include "model/io/array.h"
#include "model/io/random_weights.h"
#include "model/mano/mano_model.h"
#include "model/mano/synthetic_hand.h"
#include "model/mano_vk.h"
#include "model/ops/device.h"
#include "model/ref/gemm.h"

#include <omp.h>
#include "model/ref/mano_ref.h"
#include "model/ref/ops_ref.h"

#include "bench/lib/cpu_peak.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <thread>
#include <vector>

namespace haptic::bench {

namespace {

// The Vulkan device's FMA peak: kernels/fma_peak.comp at several chain counts (the best count
// differs between GPUs and lavapipe), enough invocations to fill a large GPU, iterations grown
// until one dispatch takes >= 2 ms (submission costs ~1 %), the fastest of twenty runs: short
// runs, of which some fall between the preemptions on a shared machine (lavapipe's threads
// compete with everyone's), so other people's load lowers the kernels' rates, not the peak.
struct VkPeak {
  double gflops = 0;
  uint32_t chains = 0, invocations = 0, iters = 0;
};

VkPeak fma_peak_vk(ops::Device& d) {
  struct Push { uint32_t iters; float seed; } push{64, 0.5f};
  // A large GPU holds ~300k resident invocations; lavapipe runs a workgroup's invocations as
  // 8-wide vectors on a thread per core and pays per workgroup, so there few groups and long
  // loops measure the FMAs rather than the scheduling.
  const uint32_t local = 64, groups = d.ctx().info().type == "cpu" ? 256 : 8192;
  d.arena().reset();
  auto out = d.arena().alloc(size_t(local) * groups * 4);
  VkPeak best;
  for (const uint32_t chains : {1u, 2u, 3u, 4u, 8u}) {
    const auto& p = d.pipes().get("fma_peak", kernels::get("fma_peak").code(), 1, sizeof(Push),
                                  std::vector<uint32_t>{local, chains});
    auto once = [&] {
      const auto t0 = std::chrono::steady_clock::now();
      d.rec().begin();
      d.rec().dispatch(p, {hvk::out(out)}, &push, sizeof(push), groups);
      d.rec().submit();
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    };
    push.iters = 64;
    double s = once();
    while (s < 0.002 && push.iters < (1u << 22)) {
      push.iters *= 2;
      s = once();
    }
    for (int r = 0; r < 20; ++r) s = std::min(s, once());
    // fma_peak.comp: 4 rounds of CHAINS vec4 FMAs per iteration.
    const double g = double(local) * groups * push.iters * 4 * chains * 4 * 2 / s * 1e-9;
    if (g > best.gflops) best = {g, chains, local * groups, push.iters};
  }
  return best;
}

std::string describe(const VkPeak& p) {
  char b[160];
  std::snprintf(b, sizeof b, "%u vec4 chains x %u invocations x %u iterations: %.1f GFLOP/s",
                p.chains, p.invocations, p.iters, p.gflops);
  return b;
}

// ns per lane and vec4 of a load at per-lane addresses through a storage buffer and through
// a texel buffer (kernels/load_probe.comp): what decides how lavapipe's kernels read.
struct LoadCost {
  double ssbo_ns = 0, texel_ns = 0;
};

LoadCost load_probe_vk(ops::Device& d) {
  struct Push { uint32_t n, iters; } push{4096, 1024};
  const uint32_t local = 64, groups = d.ctx().info().type == "cpu" ? 256 : 8192;
  d.arena().reset();
  auto table = d.upload(uniform_floats(size_t(push.n) * 4, 5));
  auto out = d.arena().alloc(size_t(local) * groups * 4);
  LoadCost c;
  for (const bool texel : {false, true}) {
    const char* name = texel ? "load_probe_texel" : "load_probe_ssbo";
    const auto& p = d.pipes().get(name, kernels::get(name).code(), 2, sizeof(Push), {},
                                  texel ? 0b01u : 0u);
    const hvk::Binding in = texel ? hvk::in_texels(table, VK_FORMAT_R32G32B32A32_SFLOAT) : hvk::in(table);
    double best = 1e30;
    for (int r = 0; r < 5; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      d.rec().begin();
      d.rec().dispatch(p, {in, hvk::out(out)}, &push, sizeof(push), groups);
      d.rec().submit();
      best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    (texel ? c.texel_ns : c.ssbo_ns) = best / (double(local) * groups * push.iters) * 1e9;
  }
  return c;
}

struct Row {
  std::string op, shape;
  double flops = 0, bytes = 0;  // rate in GFLOP/s where flops, else GB/s
  double vk_s = 0, cpu_s = 0;
  // Matmuls: the product alone on each GEMM library, and the one the CPU path's table picks.
  std::vector<std::pair<std::string, double>> lib_s;
  std::string picked;
  bool serial = false;  // run on one thread (ref::gemm_runs_serial)
};

struct Ctx {
  const Options& o;
  ops::Device& d;
  std::vector<Row> rows;
  bool want(const std::string& op) const {
    return o.filter.empty() || op.find(o.filter) != std::string::npos;
  }
};

void matmuls(Ctx& c) {
  struct Mm { int M, N, K; bool gelu, res, f16; std::string what; };
  const int Mv = c.o.images * 192;  // ViT tokens of the window's images (released grid 16x12)
  std::vector<Mm> mms = {
      {Mv, 3840, 1280, false, false, false, "vit qkv"},
      {Mv, 1280, 1280, false, true, false, "vit proj+res"},
      {Mv, 5120, 1280, true, false, false, "vit fc1+gelu"},
      {Mv, 1280, 5120, false, true, false, "vit fc2+res"},
      {Mv, 5120, 1280, true, false, true, "vit fc1+gelu f16w"},
      {std::max(1, c.o.images / 2) * 192, 6144, 1280, false, false, false, "dec to_kv x6 blocks"},
      {8, 512, 1024, false, false, false, "dec to_q"},
      {8, 1024, 512, false, true, false, "dec to_out+res"},
      {8, 1024, 1024, true, false, false, "dec ff1+gelu"},
  };
  if (c.o.quick) mms.resize(2);
  for (const Mm& m : mms) {
    const std::string op = "matmul " + m.what;
    if (!c.want(op)) continue;
    c.d.arena().reset();
    auto X = uniform_floats(size_t(m.M) * m.K, 1), W = uniform_floats(size_t(m.N) * m.K, 2, -0.03f, 0.03f),
         b = uniform_floats(m.N, 3);
    std::vector<float> Y(size_t(m.M) * m.N), R = uniform_floats(Y.size(), 4);
    ops::Linear l;
    l.x = c.d.upload(X);
    if (m.f16) {
      std::vector<uint16_t> h(W.size() + (W.size() & 1));
      for (size_t i = 0; i < W.size(); ++i) h[i] = float_to_half(W[i]);
      l.w = c.d.upload_bytes(h.data(), h.size() * 2);
      l.w_f16 = true;
    } else {
      l.w = c.d.upload(W);
    }
    l.b = c.d.upload(b);
    if (m.res) l.r = c.d.upload(R);
    l.y = c.d.zeros(Y.size());
    l.M = m.M; l.N = m.N; l.K = m.K;
    l.act = m.gelu ? ref::Act::Gelu : ref::Act::None;
    Row r;
    r.op = op;
    r.shape = std::to_string(m.M) + "x" + std::to_string(m.N) + "x" + std::to_string(m.K);
    r.flops = 2.0 * m.M * m.N * m.K;
    r.vk_s = median_seconds([&] { c.d.rec().begin(); ops::linear(c.d.gpu(), l); c.d.rec().submit(); },
                            c.o.repeats);
    auto cpu = [&] {
      ref::linear(X.data(), W.data(), b.data(), Y.data(), m.M, m.N, m.K, l.act,
                  m.res ? R.data() : nullptr);
    };
    r.cpu_s = median_seconds(cpu, c.o.repeats);
    r.picked = ref::gemm_backend_name(ref::gemm_backend_for(m.M, m.N, m.K));
    // The product alone on every library the table chooses among, the same run, in the mode
    // (serial or threaded) the CPU path runs this shape in.
    const bool serial = ref::gemm_runs_serial(m.M, m.N, m.K);
    for (ref::GemmBackend lib : ref::kAllGemmBackends) {
      if (!ref::gemm_backend_runs(lib, serial)) continue;
      r.lib_s.emplace_back(ref::gemm_backend_name(lib), median_seconds([&] {
        ref::gemm_nt_on(lib, serial, X.data(), m.K, W.data(), m.K, Y.data(), m.N, m.M, m.N, m.K, 0.f);
      }, c.o.repeats));
    }
    r.serial = serial;
    c.rows.push_back(r);
  }
}

void attentions(Ctx& c) {
  struct At { int batch, heads, Lq, Lk, dh; const char* what; };
  std::vector<At> ats = {{c.o.images, 16, 192, 192, 80, "vit window"},
                         {8, 8, 1, 192, 64, "dec cross"},
                         {1, 8, 8, 8, 64, "dec cross-view"}};
  if (c.o.quick) ats.resize(1);
  for (const At& a : ats) {
    const std::string op = std::string("attention ") + a.what;
    if (!c.want(op)) continue;
    c.d.arena().reset();
    const int inner = a.heads * a.dh;
    auto q = uniform_floats(size_t(a.batch) * a.Lq * inner, 5), kv = uniform_floats(size_t(a.batch) * a.Lk * inner * 2, 6);
    std::vector<float> out(size_t(a.batch) * a.Lq * inner);
    ops::Attention at;
    at.q = c.d.upload(q);
    at.k = c.d.upload(kv); at.ldk = 2 * inner;
    at.v = at.k; at.v_off = inner; at.ldv = 2 * inner;
    at.o = c.d.zeros(out.size());
    at.batch = a.batch; at.heads = a.heads; at.Lq = a.Lq; at.Lk = a.Lk; at.dh = a.dh;
    at.scale = 1.f / std::sqrt(float(a.dh));
    Row r;
    r.op = op;
    r.shape = std::to_string(a.batch) + "x" + std::to_string(a.heads) + "h " + std::to_string(a.Lq) +
              "q " + std::to_string(a.Lk) + "k d" + std::to_string(a.dh);
    r.flops = 4.0 * a.batch * a.heads * a.Lq * a.Lk * a.dh;
    r.vk_s = median_seconds([&] { c.d.rec().begin(); ops::attention(c.d.gpu(), at); c.d.rec().submit(); },
                            c.o.repeats);
    r.cpu_s = median_seconds([&] {
      ref::attention(q.data(), inner, kv.data(), 2 * inner, kv.data() + inner, 2 * inner,
                     out.data(), inner, a.batch, a.heads, a.Lq, a.Lk, a.dh, at.scale);
    }, c.o.repeats);
    c.rows.push_back(r);
  }
}

void layernorms(Ctx& c) {
  if (!c.want("layernorm vit")) return;
  c.d.arena().reset();
  const int n = c.o.images * 192, cols = 1280;
  auto x = uniform_floats(size_t(n) * cols, 7), g = uniform_floats(cols, 8), b = uniform_floats(cols, 9);
  std::vector<float> y(x.size());
  auto sx = c.d.upload(x), sg = c.d.upload(g), sb = c.d.upload(b), sy = c.d.zeros(y.size());
  Row r;
  r.op = "layernorm vit";
  r.shape = std::to_string(n) + "x" + std::to_string(cols);
  r.bytes = 2.0 * x.size() * 4;
  r.vk_s = median_seconds([&] {
    c.d.rec().begin();
    ops::layernorm(c.d.gpu(), sx, sg, sb, sy, n, cols, 1e-6f);
    c.d.rec().submit();
  }, c.o.repeats);
  r.cpu_s = median_seconds([&] { ref::layernorm(x.data(), g.data(), b.data(), y.data(), n, cols, 1e-6f); },
                           c.o.repeats);
  c.rows.push_back(r);
}

void lbs(Ctx& c) {
  if (!c.want("lbs")) return;
  const ManoModel m = mano_from_arrays(make_synthetic_hand(1), "mano.", "synthetic hand");
  const int N = c.o.quick ? 16 : 512;  // one window's hands; a long clip's
  c.d.arena().reset();
  hvk::Arena weights(c.d.ctx(), 16ull << 20), acts(c.d.ctx(), 64ull << 20);
  ManoVk vk(m, c.d, weights);
  ref::ManoRef cpu(m);
  // Small random rotations (orthonormalised through 6D) and shapes.
  std::vector<float> six = uniform_floats(size_t(N) * m.J * 6, 10, -0.3f, 0.3f);
  for (size_t i = 0; i < six.size(); i += 6) { six[i] += 1.f; six[i + 4] += 1.f; }
  std::vector<float> R(size_t(N) * m.J * 9), betas = uniform_floats(size_t(N) * m.nb, 11);
  ref::rot6d_to_matrix(six.data(), R.data(), int64_t(N) * m.J);
  const hvk::Slice sR = c.d.upload(R), sb = c.d.upload(betas);
  Row r;
  r.op = "lbs mano";
  r.shape = std::to_string(N) + " hands x " + std::to_string(m.V) + " verts";
  // Per vertex: shape blend (3·nb), pose correctives (3·9(J-1)), 4x3 skinning blend over J.
  r.flops = 2.0 * N * m.V * (3.0 * m.nb + 3.0 * 9 * (m.J - 1) + 12.0 * m.J + 12);
  r.vk_s = median_seconds([&] {
    acts.reset();
    c.d.rec().begin();
    vk.record(c.d.gpu(), acts, sR, 0, sb, 0, uint32_t(m.nb), N);
    c.d.rec().submit();
  }, c.o.repeats);
  r.cpu_s = median_seconds([&] { cpu.forward(R.data(), betas.data(), N); }, c.o.repeats);
  c.rows.push_back(r);
}

// Every GEMM library at every matmul row's shape, as % of the CPU's measured FMA peak (the
// product alone: no bias, activation or residual), and the one the CPU path's table picked.
void gemm_library_table(const std::vector<Row>& rows, double cpu_peak) {
  bool header = false;
  for (const Row& r : rows) {
    if (r.lib_s.empty()) continue;
    if (!header) {
      std::printf("\nGEMM libraries, the product alone, %% of the CPU peak %.1f GFLOP/s "
                  "(* = the table's pick; 1t: a small product, run on one thread):\n%-24s %-21s",
                  cpu_peak, "op", "shape");
      for (ref::GemmBackend lib : ref::kAllGemmBackends)
        if (ref::gemm_backend_available(lib)) std::printf(" %11s", ref::gemm_backend_name(lib));
      std::printf("\n");
      header = true;
    }
    std::printf("%-24s %-21s", r.op.c_str(), (r.shape + (r.serial ? " 1t" : "")).c_str());
    for (ref::GemmBackend lib : ref::kAllGemmBackends) {
      if (!ref::gemm_backend_available(lib)) continue;
      const std::string name = ref::gemm_backend_name(lib);
      char cell[32] = "-";  // a library that does not run this mode
      for (const auto& [l, s] : r.lib_s)
        if (l == name)
          std::snprintf(cell, sizeof cell, "%s%.1f%%", l == r.picked ? "*" : "",
                        100 * r.flops / s * 1e-9 / cpu_peak);
      std::printf(" %11s", cell);
    }
    std::printf("\n");
  }
}

}  // namespace

int run_kernels(const Options& o, Sink& out) {
  ops::Device d(o.device);
  const std::string dev = d.ctx().info().name, cpu_dev = cpu_device_name();
  // The peaks before and after the rows: the larger bounds them, the two show how the load on
  // the machine changed meanwhile.
  const VkPeak vk_before = fma_peak_vk(d);
  const CpuPeak cpu_before = measure_cpu_peak();
  std::printf("vulkan device: %s (%s), FMA peak shader before the rows: %s\n", dev.c_str(),
              d.ctx().info().type.c_str(), describe(vk_before).c_str());
  std::printf("cpu path: %s, FMA peak before the rows: %s\n", cpu_dev.c_str(),
              describe(cpu_before).c_str());
  const LoadCost loads = load_probe_vk(d);
  std::printf("vulkan loads at per-lane addresses: storage buffer %.2f ns, texel buffer %.2f ns per "
              "lane and vec4 (all threads)\n", loads.ssbo_ns, loads.texel_ns);
  out.line(nlohmann::json{{"kind", "load_cost"}, {"device", dev}, {"backend", "vulkan"},
                          {"ssbo_ns_per_lane_vec4", loads.ssbo_ns},
                          {"texel_ns_per_lane_vec4", loads.texel_ns}});

  Ctx c{o, d, {}};
  matmuls(c);
  attentions(c);
  layernorms(c);
  lbs(c);

  const VkPeak vk_after = fma_peak_vk(d);
  const CpuPeak cpu_after = measure_cpu_peak();
  std::printf("vulkan FMA peak shader after the rows: %s\n", describe(vk_after).c_str());
  std::printf("cpu FMA peak after the rows: %s\n", describe(cpu_after).c_str());
  // HAPTIC_BENCH_PEAK_SCALE (a test hook, tests/py/test_bench_peak.py) scales both peaks, so a
  // test can see a row above its peak fail.
  const char* scale_env = std::getenv("HAPTIC_BENCH_PEAK_SCALE");
  const double scale = scale_env ? std::atof(scale_env) : 1.0;
  if (scale_env) std::printf("HAPTIC_BENCH_PEAK_SCALE: the peaks below are scaled by %g\n", scale);
  const double peak = scale * std::max(vk_before.gflops, vk_after.gflops);
  const double cpu_peak = scale * std::max(cpu_before.gflops, cpu_after.gflops);
  double load[3] = {0, 0, 0};
  getloadavg(load, 3);
  std::printf("peaks used: vulkan %.1f GFLOP/s, cpu %.1f GFLOP/s (the larger of before and after); "
              "load average %.2f %.2f %.2f on %d CPUs\n",
              peak, cpu_peak, load[0], load[1], load[2], int(std::thread::hardware_concurrency()));
  auto vk_json = [&](const VkPeak& p, const char* when) {
    return nlohmann::json{{"kind", "peak"}, {"device", dev}, {"backend", "vulkan"}, {"when", when},
                          {"gflops", p.gflops}, {"chains", p.chains},
                          {"invocations", p.invocations}, {"iters", p.iters}};
  };
  auto cpu_json = [&](const CpuPeak& p, const char* when) {
    return nlohmann::json{{"kind", "peak"}, {"device", cpu_dev}, {"backend", "cpu"},
                          {"when", when}, {"gflops", p.gflops},
                          {"median_burst_gflops", p.median_gflops}, {"isa", p.isa},
                          {"lanes", p.lanes}, {"chains", p.chains}, {"threads", p.threads},
                          {"ghz", p.ghz}, {"add_chain_ghz", p.add_ghz}, {"mul_chain_ghz", p.mul_ghz},
                          {"fma_per_cycle_per_thread", p.fma_per_cycle}};
  };
  out.line(vk_json(vk_before, "before"));
  out.line(vk_json(vk_after, "after"));
  out.line(cpu_json(cpu_before, "before"));
  out.line(cpu_json(cpu_after, "after"));

  int over = 0;
  std::printf("\n%-24s %-22s %11s %8s %6s %11s %8s %6s %8s %9s\n", "op", "shape", "vulkan us",
              "rate", "%peak", "cpu us", "rate", "%peak", "vk/cpu", "cpu gemm");
  for (const Row& r : c.rows) {
    const double work = r.flops ? r.flops : r.bytes;
    const double vk = work / r.vk_s * 1e-9, cpu = work / r.cpu_s * 1e-9;
    const char* unit = r.flops ? "gflops" : "gbps";
    // A row whose rate (on either backend, any GEMM library) is above its device's peak fails.
    const bool vk_over = r.flops && vk > peak;
    bool cpu_over = r.flops && cpu > cpu_peak;
    for (const auto& [lib, s] : r.lib_s) cpu_over = cpu_over || r.flops / s * 1e-9 > cpu_peak;
    over += (vk_over ? 1 : 0) + (cpu_over ? 1 : 0);
    std::printf("%-24s %-22s %11.1f %8.2f %6.1f %11.1f %8.2f %6.1f %8.3f %9s%s%s%s\n", r.op.c_str(),
                r.shape.c_str(), r.vk_s * 1e6, vk, r.flops ? 100 * vk / peak : 0.0, r.cpu_s * 1e6,
                cpu, r.flops ? 100 * cpu / cpu_peak : 0.0, r.cpu_s / r.vk_s,
                (r.picked + (r.serial ? " 1t" : "")).c_str(),
                r.flops ? "" : "  (GB/s)", vk_over ? "  FAIL: vulkan above its peak" : "",
                cpu_over ? "  FAIL: cpu above its peak" : "");
    nlohmann::json j = {{"kind", "kernel"}, {"op", r.op}, {"shape", r.shape}, {"device", dev},
                        {"backend", "vulkan"}, {"us", r.vk_s * 1e6}, {unit, vk},
                        {"device_peak_gflops", peak}, {"vk_over_cpu_speed", r.cpu_s / r.vk_s},
                        {"above_peak", vk_over}};
    if (!r.flops) j["gflops"] = nullptr;
    out.line(j);
    j["device"] = cpu_dev;
    j["backend"] = "cpu";
    j["us"] = r.cpu_s * 1e6;
    j[unit] = cpu;
    j["device_peak_gflops"] = cpu_peak;
    j["above_peak"] = r.flops && cpu > cpu_peak;
    j.erase("vk_over_cpu_speed");
    if (!r.picked.empty()) {
      j["gemm"] = r.picked;
      j["gemm_threads"] = r.serial ? 1 : omp_get_max_threads();
    }
    out.line(j);
    for (const auto& [lib, s] : r.lib_s) {
      j["kind"] = "gemm_library";
      j["device"] = cpu_dev;
      j["gemm"] = lib;
      j["us"] = s * 1e6;
      j[unit] = r.flops / s * 1e-9;
      j["above_peak"] = r.flops / s * 1e-9 > cpu_peak;
      out.line(j);
    }
  }
  gemm_library_table(c.rows, cpu_peak);
  return over;
}

}  // namespace haptic::bench
