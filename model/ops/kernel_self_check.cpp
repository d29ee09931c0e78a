#include "model/ops/kernel_self_check.h"

#include "model/io/array.h"
#include "model/io/random_weights.h"
#include "model/ops/detector_ops.h"
#include "model/mano/mano_model.h"
#include "model/mano/synthetic_hand.h"
#include "model/mano_vk.h"
#include "model/ops/device.h"
#include "model/ref/mano_ref.h"
#include "model/ref/conv_ref.h"
#include "model/ref/ops_ref.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>

namespace haptic::ops {

namespace {

constexpr double kU = 5.9604644775390625e-8;  // 2^-24, float32's unit roundoff

// What Auto uses per device while (and after) the check ran there; unset: the default.
struct Choice {
  std::optional<MatmulKernel> f32, f16;
  std::optional<bool> rows;
  std::optional<ConvKernel> conv;
  std::optional<bool> ln_rows;
  std::optional<bool> mano_lp;
};

std::mutex g_mu;                              // guards the two maps (held briefly)
std::map<std::string, Choice> g_choice;       // by device key
std::map<std::string, SelfCheck> g_result;
std::mutex g_run_mu;                          // one check at a time

// A device in this process as a profile shows it: its index and name (the loader's list does
// not change) and the profile (engine/device_profile.h), whose kernels and features differ.
std::string key(const hvk::DeviceInfo& d) { return std::to_string(d.index) + ":" + d.name + ":" + d.profile; }

Choice choice_of(const hvk::DeviceInfo& d) {
  std::lock_guard<std::mutex> l(g_mu);
  auto it = g_choice.find(key(d));
  return it == g_choice.end() ? Choice{} : it->second;
}

void set_choice(const hvk::DeviceInfo& d, const Choice& c) {
  std::lock_guard<std::mutex> l(g_mu);
  g_choice[key(d)] = c;
}

// The device side of one check: a small arena of its own (the device's is the caller's) and
// the device's transfers and recorder.
struct Bench {
  Device& d;
  hvk::Arena arena;
  explicit Bench(Device& dev) : d(dev), arena(dev.ctx(), 4ull << 20) {}
  hvk::Slice put(const void* p, size_t bytes) {
    hvk::Slice s = arena.alloc(bytes);
    d.xfer().upload(s, p, bytes);
    return s;
  }
  hvk::Slice put(const std::vector<float>& v) { return put(v.data(), v.size() * 4); }
  std::vector<float> get(const hvk::Slice& s, size_t n) {
    std::vector<float> v(n);
    d.xfer().download(s, v.data(), n * 4);
    return v;
  }
};

// The worst |got - want| / tol over the outputs; `corrupt` spoils one output first (the
// forced failure), as a broken kernel would.
double worst(std::vector<float> got, const std::vector<float>& want,
             const std::vector<double>& tol, bool corrupt) {
  if (corrupt) got[got.size() / 2] += 1.f + std::abs(got[got.size() / 2]);
  double w = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    const double e = std::abs(double(got[i]) - want[i]) / tol[i];
    w = std::max(w, std::isfinite(e) ? e : 1e300);  // NaN or Inf from the device: a failure
  }
  return w;
}

// Y = act(X·Wᵀ + b) + R on three problems that reach the kernels' edges: M 40, N 72, K 68
// with a bias as the ViT's qkv (16-row register blocks and a partial one, a 64-wide tile and an
// edge; K a multiple of 4 for the lanes kernel's vec4s, not of the matrix units' 16 or the
// slabs' 32); M 72, N 136 with the GELU epilogue (more than one workgroup row and column on
// every variant: 64×64 tiles, 16×16 lane blocks); M 5, N 72, K 20 with the residual (the
// few-row path of M ≤ 8, a K tail below one slab). Tolerance per output, from the float32 dot
// product's rounding: both sides round in different orders, a random walk of ~√K·u·Σ|x·w|; 8×
// that (the tests use 4× on the kernels they run; a device may contract and order sums
// differently), ×1.13 through GELU (its slope is at most 1.13), plus 4 ulp of the result and of
// the residual, and erf's 1.2e-7 relative error of the pre-activation; the matrix-unit kernel
// also rounds X to fp16 (2^-11 relative) on the way in. A kernel that drops or misplaces one
// product term misses by |x·w| ~ Σ|x·w|/K, over 50× this; a wrong epilogue by O(1).
double check_matmul(Bench& b, bool f16, bool coop, bool corrupt) {
  struct Problem {
    int M, N, K;
    ref::Act act;
    bool residual;
  };
  double w_all = 0;
  for (const Problem& p : {Problem{40, 72, 68, ref::Act::None, false}, Problem{72, 136, 68, ref::Act::Gelu, false},
                           Problem{5, 72, 20, ref::Act::None, true}}) {
    const int M = p.M, N = p.N, K = p.K;
    const uint64_t seed = 11 + 7 * uint64_t(M);
    auto X = uniform_floats(size_t(M) * K, seed, -1.f, 1.f), W = uniform_floats(size_t(N) * K, seed + 1, -0.5f, 0.5f),
         bias = uniform_floats(N, seed + 2, -1.f, 1.f), R = uniform_floats(size_t(M) * N, seed + 3, -1.f, 1.f);
    std::vector<uint16_t> Wh;
    if (f16) {
      Wh.resize(W.size());
      for (size_t i = 0; i < W.size(); ++i) W[i] = half_to_float(Wh[i] = float_to_half(W[i]));
    }
    std::vector<float> want(size_t(M) * N), pre(size_t(M) * N);
    ref::linear(X.data(), W.data(), bias.data(), want.data(), M, N, K, p.act, p.residual ? R.data() : nullptr);
    ref::linear(X.data(), W.data(), bias.data(), pre.data(), M, N, K, ref::Act::None, nullptr);
    b.arena.reset();
    Linear l;
    l.x = b.put(X);
    l.w = f16 ? b.put(Wh.data(), Wh.size() * 2) : b.put(W);
    l.w_f16 = f16;
    l.b = b.put(bias);
    if (p.residual) l.r = b.put(R);
    l.y = b.put(std::vector<float>(want.size(), 0.f));
    l.M = M; l.N = N; l.K = K;
    l.act = p.act;
    b.d.rec().begin();
    linear(b.d.gpu(), l, "self-check matmul");
    b.d.rec().submit();
    std::vector<double> tol(want.size());
    const double slope = p.act == ref::Act::Gelu ? 1.13 : 1.0;
    for (int m = 0; m < M; ++m)
      for (int n = 0; n < N; ++n) {
        double s = 0;
        for (int k = 0; k < K; ++k) s += std::abs(double(X[size_t(m) * K + k]) * W[size_t(n) * K + k]);
        const size_t i = size_t(m) * N + n;
        tol[i] = slope * 8 * std::sqrt(double(K)) * kU * s + 4 * kU * (std::abs(want[i]) + (p.residual ? std::abs(R[i]) : 0)) +
                 (p.act == ref::Act::Gelu ? 1.2e-7 * std::abs(pre[i]) : 0) + 1e-30;
        if (coop) tol[i] += slope * std::ldexp(s, -11);
      }
    w_all = std::max(w_all, worst(b.get(l.y, want.size()), want, tol, corrupt));
  }
  return w_all;
}

// One image's ViT attention rows in small: 2 heads of the ViT's 80 dimensions (its pipeline),
// 5 queries over 7 keys, and 3 queries over 150 keys (more than the generic kernel's 64 keys
// per pass: the online softmax rescales its running sums twice), Q, K, V interleaved as the qkv
// matmul writes them. Outputs are convex combinations of V (|v| <= 2), whatever the number of
// keys; the logits (|q·k·scale| <= 4·√dh) carry a dh-term dot product's rounding into the
// weights: 8·√dh·u·max|v|·(1 + max|logit|), as tests/test_ops_vk.
double check_attention(Bench& b, bool corrupt) {
  const int heads = 2, dh = 80, inner = heads * dh, ld = 3 * inner;
  double w_all = 0;
  for (auto [Lq, Lk] : {std::pair{5, 7}, {3, 150}}) {
    auto q = uniform_floats(size_t(Lq) * ld, 21 + Lk, -2.f, 2.f), kv = uniform_floats(size_t(Lk) * ld, 22 + Lk, -2.f, 2.f);
    const float scale = 1.f / std::sqrt(float(dh));
    std::vector<float> want(size_t(Lq) * inner);
    ref::attention(q.data(), ld, kv.data() + inner, ld, kv.data() + 2 * inner, ld, want.data(),
                   inner, 1, heads, Lq, Lk, dh, scale);
    b.arena.reset();
    Attention a;
    a.q = b.put(q); a.ldq = ld;
    a.k = b.put(kv); a.k_off = inner; a.ldk = ld;
    a.v = a.k; a.v_off = 2 * inner; a.ldv = ld;
    a.o = b.put(std::vector<float>(want.size(), 0.f));
    a.heads = heads; a.Lq = Lq; a.Lk = Lk; a.dh = dh; a.scale = scale;
    b.d.rec().begin();
    attention(b.d.gpu(), a, "self-check attention");
    b.d.rec().submit();
    const double t = 8 * std::sqrt(double(dh)) * kU * 2.0 * (1 + 4 * std::sqrt(double(dh)));
    w_all = std::max(w_all, worst(b.get(a.o, want.size()), want, std::vector<double>(want.size(), t), corrupt));
  }
  return w_all;
}

// Three rows of the ViT's 1280 columns (its pipeline), offset mean on purpose. Normalised
// values are O(3); mean and variance are sums of `cols` terms: 2·√cols·u·4 plus 8 ulp of the
// largest output, as tests/test_ops_vk.
double check_layernorm(Bench& b, bool corrupt) {
  const int rows = 3, cols = 1280;
  auto x = uniform_floats(size_t(rows) * cols, 31, -3.f, 5.f), g = uniform_floats(cols, 32, -1.f, 1.f),
       be = uniform_floats(cols, 33, -1.f, 1.f);
  std::vector<float> want(x.size());
  ref::layernorm(x.data(), g.data(), be.data(), want.data(), rows, cols, 1e-6f);
  b.arena.reset();
  auto sx = b.put(x), sg = b.put(g), sb = b.put(be), sy = b.put(std::vector<float>(x.size(), 0.f));
  b.d.rec().begin();
  layernorm(b.d.gpu(), sx, sg, sb, sy, rows, cols, 1e-6f, 0, 0, 0, 0, "self-check layernorm");
  b.d.rec().submit();
  double mx = 0;
  for (float v : want) mx = std::max(mx, double(std::abs(v)));
  const double t = 2 * std::sqrt(double(cols)) * kU * 4.0 + 8 * kU * mx;
  return worst(b.get(sy, want.size()), want, std::vector<double>(want.size(), t), corrupt);
}

// The detector's convolutions in small: a 3×3 SAME conv of 8 to 24 channels (below 128, the
// lanes kernel's pixel blocks; I % 4 == 0, its vec4 loads), the same 8 channels to 136 (from
// 128 output channels the lanes kernel takes channel blocks instead, and 136 leaves a partial
// one), and a 3×3 stride-2 depthwise of 16 channels, all with a bias, fp16 filters (what both
// sides see). Tolerance per output as the matmul's for its n-term sum (n = 72 and 9), Σ|x·w|
// from the reference on |x| and |w|.
double check_conv(Bench& b, bool corrupt) {
  using tflite::Activation;
  using tflite::Padding;
  auto halves = [](std::vector<float>& w) {
    std::vector<uint16_t> h(w.size() + (w.size() & 1), 0);
    for (size_t i = 0; i < w.size(); ++i) w[i] = half_to_float(h[i] = float_to_half(w[i]));
    return h;
  };
  auto absv = [](std::vector<float> v) {
    for (float& x : v) x = std::abs(x);
    return v;
  };
  double w_all = 0;
  struct Problem {
    bool dw;
    int C, O, h, w;
  };
  for (const Problem& pr : {Problem{false, 8, 24, 9, 11}, Problem{false, 8, 136, 5, 6}, Problem{true, 16, 16, 9, 11}}) {
    const bool dw = pr.dw;
    const int C = pr.C, O = pr.O, k = 3, stride = dw ? 2 : 1;
    const ref::Nhwc xs{1, pr.h, pr.w, C};
    const ref::Window win{k, k, stride, stride, Padding::Same, Activation::None};
    const ref::Nhwc ys{1, ref::tflite_axis(xs.h, k, stride, win.padding).out,
                       ref::tflite_axis(xs.w, k, stride, win.padding).out, O};
    auto x = uniform_floats(xs.size(), dw ? 41 : 42 + O, -1.f, 1.f), bias = uniform_floats(O, 43, -1.f, 1.f);
    auto w = uniform_floats(size_t(dw ? 1 : O) * k * k * C, dw ? 44 : 45, -0.5f, 0.5f);
    const std::vector<uint16_t> wh = halves(w);
    std::vector<float> want(ys.size()), sum_abs(ys.size());
    const auto ax = absv(x), aw = absv(w);
    if (dw) {
      ref::depthwise_conv2d(x.data(), xs, w.data(), bias.data(), want.data(), ys, win);
      ref::depthwise_conv2d(ax.data(), xs, aw.data(), nullptr, sum_abs.data(), ys, win);
    } else {
      ref::conv2d(x.data(), xs, w.data(), bias.data(), want.data(), ys, win);
      ref::conv2d(ax.data(), xs, aw.data(), nullptr, sum_abs.data(), ys, win);
    }
    b.arena.reset();
    const hvk::Slice xd = b.put(x), wd = b.put(wh.data(), wh.size() * 2),
                     yd = b.put(std::vector<float>(ys.size(), 0.f));
    Epilogue ep;
    ep.bias = b.put(bias);
    b.d.rec().begin();
    if (dw)
      depthwise_conv2d(b.d.gpu(), {xd, xs, wd, yd, ys, win, ep, ConvKernel::Auto}, "self-check depthwise");
    else
      conv2d(b.d.gpu(), {xd, xs, wd, yd, ys, win, ep, ConvKernel::Auto}, "self-check conv2d");
    b.d.rec().submit();
    const double n = dw ? k * k : double(k) * k * C;
    std::vector<double> tol(ys.size());
    for (size_t i = 0; i < tol.size(); ++i)
      tol[i] = 8 * std::sqrt(n) * kU * sum_abs[i] + 4 * kU * (std::abs(want[i]) + std::abs(bias[i % O])) + 1e-30;
    w_all = std::max(w_all, worst(b.get(yd, ys.size()), want, tol, corrupt && !dw));
  }
  return w_all;
}

// MANO on the synthetic hand of MANO's sizes (778 vertices, 16 joints, 10 shape and 135
// corrective components: the network's texel counts, so a variant that does not fit the device
// here does not fit there either) at 20 hands (the lp kernel's blocks of 16 items leave a short
// last one) in random poses. Tolerance 1e-5 of the largest coordinate for every output, as
// tests/test_mano_vk.cpp: the float32 kernel against the reference's double accumulation of
// 135-term corrective and 16-term skinning sums of O(0.1 m) values; a wrong index or weight
// moves a vertex by millimetres, 100x more.
double check_mano(Bench& b, bool corrupt) {
  static const ManoModel m = mano_from_arrays(make_synthetic_hand(7), "mano.", "synthetic hand");
  const int N = 20;
  auto R = std::vector<float>(size_t(N) * m.J * 9), betas = uniform_floats(size_t(N) * m.nb, 51, -2.f, 2.f);
  const auto axes = uniform_floats(size_t(N) * m.J * 3, 52, -0.6f, 0.6f);
  for (int i = 0; i < N * m.J; ++i) {  // Rodrigues' formula, angles up to ~1 rad
    const double x = axes[3 * i], y = axes[3 * i + 1], z = axes[3 * i + 2], t = std::sqrt(x * x + y * y + z * z);
    const double c = std::cos(t), s = std::sin(t), k = t > 0 ? 1 / t : 0, u = x * k, v = y * k, w = z * k;
    const double r[9] = {c + u * u * (1 - c),     u * v * (1 - c) - w * s, u * w * (1 - c) + v * s,
                         v * u * (1 - c) + w * s, c + v * v * (1 - c),     v * w * (1 - c) - u * s,
                         w * u * (1 - c) - v * s, w * v * (1 - c) + u * s, c + w * w * (1 - c)};
    for (int e = 0; e < 9; ++e) R[size_t(i) * 9 + e] = float(r[e]);
  }
  const ref::ManoOutput want = ref::ManoRef(m).forward(R.data(), betas.data(), N);
  b.arena.reset();
  hvk::Arena arena(b.d.ctx(), 8ull << 20);  // the model's 2.7 MB (both corrective layouts) and outputs
  ManoVk mano(m, b.d, arena);
  const hvk::Slice r = b.put(R), be = b.put(betas);
  b.d.rec().begin();
  const ManoVk::Out o = mano.record(b.d.gpu(), arena, r, 0, be, 0, uint32_t(m.nb), N);
  b.d.rec().submit();
  double w_all = 0;
  for (auto [got, ref_v] : {std::pair{o.vertices, &want.vertices}, {o.joints, &want.joints}}) {
    double mx = 0;
    for (float x : *ref_v) mx = std::max(mx, double(std::abs(x)));
    w_all = std::max(w_all, worst(b.get(got, ref_v->size()), *ref_v,
                                  std::vector<double>(ref_v->size(), 1e-5 * mx), corrupt));
  }
  return w_all;
}

// A variant: its name, how Auto is pointed at it while it runs, and its shaders (one of them
// must run for the variant to count as supported on the device).
struct Variant {
  std::string name;
  std::optional<MatmulKernel> mm;
  std::optional<bool> rows;
  std::optional<ConvKernel> conv;
  std::optional<bool> ln_rows;
  std::optional<bool> mano_lp;
  std::vector<std::string> shaders;
};

// A variant pointing one of Auto's choices at `value` (aggregate initialisation would have to
// spell out every other choice).
template <class T>
Variant variant(const char* name, std::optional<T> Variant::*choice, T value,
                std::vector<std::string> shaders) {
  Variant v;
  v.name = name;
  v.*choice = value;
  v.shaders = std::move(shaders);
  return v;
}

std::string joined(const std::set<std::string>& s) {
  std::string out;
  for (const auto& x : s) out += (out.empty() ? "" : ", ") + x;
  return out;
}

std::set<std::string> forced_from_env() {
  std::set<std::string> s;
  const char* e = std::getenv("HAPTIC_SELF_CHECK_FORCE_FAIL");
  if (!e) return s;
  std::stringstream ss(e);
  for (std::string v; std::getline(ss, v, ',');)
    if (!v.empty()) s.insert(v);
  return s;
}

}  // namespace

namespace {

// The check itself; the caller holds g_run_mu.
SelfCheck run_locked(Device& d, const std::set<std::string>& force_fail) {
  const hvk::DeviceInfo& info = d.ctx().info();
  const auto t0 = std::chrono::steady_clock::now();
  const bool cpu = info.cpu_kernels;
  using MK = MatmulKernel;
  struct Family {
    const char* name;
    std::vector<Variant> variants;
    std::function<double(Bench&, const Variant&, bool)> run;
  };
  std::vector<Family> fams;
  fams.push_back({"matmul f32",
                  {cpu ? variant("matmul_lanes", &Variant::mm, MK::Lanes, {"matmul_lp"})
                       : variant("matmul_tiled", &Variant::mm, MK::Tiled, {"matmul_tiled"}),
                   variant("matmul_generic", &Variant::mm, MK::Generic, {"matmul"})},
                  [](Bench& b, const Variant&, bool c) { return check_matmul(b, false, false, c); }});
  std::vector<Variant> f16;
  if (info.coop_matmul_f16) f16.push_back(variant("matmul_coop", &Variant::mm, MK::Coop, {"matmul_coop"}));
  f16.push_back(cpu ? variant("matmul_lanes_f16w", &Variant::mm, MK::Lanes, {"matmul_lp_f16w"})
                    : variant("matmul_tiled_f16w", &Variant::mm, MK::Tiled, {"matmul_tiled_f16w"}));
  f16.push_back(variant("matmul_generic_f16w", &Variant::mm, MK::Generic, {"matmul_f16w"}));
  fams.push_back({"matmul f16w", f16, [](Bench& b, const Variant& v, bool c) {
                    return check_matmul(b, true, v.mm == MK::Coop, c);
                  }});
  std::vector<Variant> at;
  if (cpu) at.push_back(variant("attention_rows", &Variant::rows, true, {"attention_rows"}));
  at.push_back(variant("attention_generic", &Variant::rows, false, {"attention"}));
  fams.push_back({"attention", at, [](Bench& b, const Variant&, bool c) { return check_attention(b, c); }});
  std::vector<Variant> ln;
  if (cpu) ln.push_back(variant("layernorm_rows", &Variant::ln_rows, true, {"layernorm_rows"}));
  ln.push_back(variant("layernorm", &Variant::ln_rows, false, {"layernorm"}));
  fams.push_back({"layernorm", ln, [](Bench& b, const Variant&, bool c) { return check_layernorm(b, c); }});
  // The detector's: each of the two shapes serves the other device kind too, only slower.
  const Variant lanes = variant("conv_lanes", &Variant::conv, ConvKernel::Lanes, {"conv2d_lp", "conv2d_lp_v4"}),
                tiled = variant("conv_tiled", &Variant::conv, ConvKernel::Tiled, {"conv2d_tiled"});
  fams.push_back({"conv", cpu ? std::vector<Variant>{lanes, tiled} : std::vector<Variant>{tiled, lanes},
                  [](Bench& b, const Variant&, bool c) { return check_conv(b, c); }});
  std::vector<Variant> mano;
  if (cpu) mano.push_back(variant("mano_skin_lp", &Variant::mano_lp, true, {"mano_skin_lp"}));
  mano.push_back(variant("mano_skin", &Variant::mano_lp, false, {"mano_skin"}));
  fams.push_back({"mano", mano, [](Bench& b, const Variant&, bool c) { return check_mano(b, c); }});

  Bench bench(d);
  Choice choice;
  set_choice(info, choice);
  SelfCheck res;
  res.device = info.name;
  for (const Family& f : fams) {
    FamilyCheck fc;
    fc.family = f.name;
    for (const Variant& v : f.variants) {
      Choice trial = choice;  // Auto points at this variant while it runs
      if (v.mm) (std::string(f.name) == "matmul f16w" ? trial.f16 : trial.f32) = v.mm;
      if (v.rows) trial.rows = v.rows;
      if (v.conv) trial.conv = v.conv;
      if (v.ln_rows) trial.ln_rows = v.ln_rows;
      if (v.mano_lp) trial.mano_lp = v.mano_lp;
      set_choice(info, trial);
      VariantCheck vc;
      vc.variant = v.name;
      d.rec().clear_shaders_run();
      vc.error_over_tolerance = f.run(bench, v, force_fail.count(v.name) > 0);
      const auto& ran = d.rec().shaders_run();
      vc.ran = joined(ran);
      vc.supported = std::any_of(v.shaders.begin(), v.shaders.end(),
                                 [&](const std::string& sh) { return ran.count(sh) > 0; });
      vc.pass = vc.supported && vc.error_over_tolerance <= 1.0;
      fc.tried.push_back(vc);
      if (vc.pass) {
        choice = trial;
        fc.used = v.name;
        fc.used_shaders = vc.ran;
        break;
      }
    }
    set_choice(info, choice);
    std::string bad;
    for (const auto& t : fc.tried)
      if (!t.supported) {
        bad += (bad.empty() ? "" : ", ") + t.variant + " not supported (ran " + t.ran + ")";
      } else if (!t.pass) {
        char e[64];
        std::snprintf(e, sizeof e, " fails (worst error %.3g x tolerance)", t.error_over_tolerance);
        bad += (bad.empty() ? "" : ", ") + t.variant + e;
      }
    if (fc.used.empty())
      throw std::runtime_error("kernel self-check on " + info.name + ": no " + f.name +
                               " kernel agrees with the CPU reference: " + bad +
                               "; run on the CPU path (--backend cpu) or another --device");
    if (fc.fell_back())  // the one line a fallback prints
      std::fprintf(stderr, "haptic: kernel self-check on %s: %s: %s against the CPU reference; using %s\n",
                   info.name.c_str(), f.name, bad.c_str(), fc.used.c_str());
    res.families.push_back(fc);
  }
  res.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::lock_guard<std::mutex> l(g_mu);
  g_result[key(info)] = res;
  return res;
}

}  // namespace

SelfCheck run_self_check(Device& d, const std::set<std::string>& force_fail) {
  std::lock_guard<std::mutex> run(g_run_mu);
  return run_locked(d, force_fail);
}

const SelfCheck& self_check(Device& d) {
  std::lock_guard<std::mutex> run(g_run_mu);
  const std::string k = key(d.ctx().info());
  {
    std::lock_guard<std::mutex> l(g_mu);
    auto it = g_result.find(k);
    if (it != g_result.end()) return it->second;
  }
  run_locked(d, forced_from_env());
  std::lock_guard<std::mutex> l(g_mu);
  return g_result.at(k);
}

void forget_self_checks() {
  std::lock_guard<std::mutex> run(g_run_mu);
  std::lock_guard<std::mutex> l(g_mu);
  g_choice.clear();
  g_result.clear();
}

MatmulKernel checked_matmul(const hvk::DeviceInfo& d, bool w_f16, MatmulKernel preferred) {
  const Choice c = choice_of(d);
  const auto& k = w_f16 ? c.f16 : c.f32;
  return k ? *k : preferred;
}

bool checked_attention_rows(const hvk::DeviceInfo& d, bool preferred) {
  const Choice c = choice_of(d);
  return c.rows ? *c.rows : preferred;
}

bool checked_layernorm_rows(const hvk::DeviceInfo& d, bool preferred) {
  const Choice c = choice_of(d);
  return c.ln_rows ? *c.ln_rows : preferred;
}

ConvKernel checked_conv(const hvk::DeviceInfo& d, ConvKernel preferred) {
  const Choice c = choice_of(d);
  return c.conv ? *c.conv : preferred;
}

bool checked_mano_lp(const hvk::DeviceInfo& d, bool preferred) {
  const Choice c = choice_of(d);
  return c.mano_lp ? *c.mano_lp : preferred;
}

std::string describe(const FamilyCheck& f) {
  std::string s = f.family + ": uses " + (f.used.empty() ? "none" : f.used + " (ran " + f.used_shaders + ")") + " |";
  for (size_t i = 0; i < f.tried.size(); ++i) {
    char b[128];
    const VariantCheck& t = f.tried[i];
    if (!t.supported)
      std::snprintf(b, sizeof b, "%s %s not supported (ran %s)", i ? "," : "", t.variant.c_str(), t.ran.c_str());
    else
      std::snprintf(b, sizeof b, "%s %s %s (worst error %.2g x tolerance)", i ? "," : "", t.variant.c_str(),
                    t.pass ? "pass" : "FAIL", t.error_over_tolerance);
    s += b;
  }
  return s;
}

}  // namespace haptic::ops
