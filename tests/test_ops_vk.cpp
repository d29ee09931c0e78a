// Every kernel on Vulkan against its CPU reference (model/ref/ops_ref.h), over the released
// model's shapes and odd sizes that are not multiples of any tile. Seeds are fixed and printed.
//
// Tolerances. A float32 dot product of length K differs from the exact one by at most
// K·u·Σ|x·w| (u = 2^-24), but that worst case is orders of magnitude loose: rounding errors of a
// sum behave like a random walk, ~√K·u·Σ|x·w|. Both sides round, in different orders, so we
// allow 4·√K·u·Σ|x·w| per output (plus 2 ulp of the result for the epilogue and erf's 1.2e-7
// relative error); dropping a single product term of a K=5120 sum already exceeds it ~10×.
#include "tests/vk_harness.h"

#include "model/io/array.h"
#include "model/ref/ops_ref.h"

#include <gtest/gtest-spi.h>

#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <tuple>

namespace haptic::test {
namespace {

constexpr double kU = 5.9604644775390625e-8;  // 2^-24

struct MatmulCase {
  int M, N, K;
  bool bias, gelu, residual, f16;
  ops::MatmulKernel kernel = ops::MatmulKernel::Auto;
  uint32_t x_off = 0, ldx = 0;  // X inside a wider buffer (ldx 0: K)
};

std::string name(const MatmulCase& c) {
  static const char* kernels[] = {"", "_generic", "_lanes", "_tiled", "_coop"};
  return std::to_string(c.M) + "x" + std::to_string(c.N) + "x" + std::to_string(c.K) +
         (c.bias ? "_b" : "") + (c.gelu ? "_gelu" : "") + (c.residual ? "_res" : "") +
         (c.f16 ? "_f16" : "") + kernels[static_cast<int>(c.kernel)] +
         (c.ldx ? "_ldx" + std::to_string(c.ldx) + "_off" + std::to_string(c.x_off) : "");
}

// The harness's guard regions (tests/vk_harness.h) catch a write four bytes past a buffer's
// end and one before its start, and leave a buffer written exactly to its size alone.
TEST(GuardRegions, AWriteOutsideABufferFailsTheTest) {
  for (const bool before : {false, true}) {
    VkHarness h;
    const hvk::Slice y = h.zeros(8);
    const std::vector<float> nine(9, 1.f);
    const hvk::Slice outside = before ? hvk::Slice{y.buffer, y.offset - 4, y.size + 4, nullptr, false}
                                      : hvk::Slice{y.buffer, y.offset, y.size + 4, nullptr, false};
    h.dev.xfer().upload(outside, nine.data(), nine.size() * 4);
    EXPECT_NONFATAL_FAILURE(h.check_guards(), before ? "(4 bytes before its start, 0 bytes past its end)" : "(0 bytes before its start, 4 bytes past its end)");
    const uint32_t word = VkHarness::kGuardWord;  // the guard put back: not reported again at the end
    h.dev.xfer().upload(hvk::Slice{y.buffer, before ? y.offset - 4 : y.offset + y.size, 4, nullptr, false}, &word, 4);
  }
  VkHarness h;
  const hvk::Slice y = h.zeros(8);
  h.dev.xfer().upload(y, std::vector<float>(8, 2.f).data(), 32);
  EXPECT_TRUE(h.check_guards());
  EXPECT_EQ(h.download(y, 8), std::vector<float>(8, 2.f));
}

class MatmulVk : public testing::TestWithParam<MatmulCase> {};

// The shader a forced kernel records when the device and the shape allow it.
std::string matmul_shader(ops::MatmulKernel k, bool f16) {
  using K = ops::MatmulKernel;
  const std::string w = f16 ? "_f16w" : "";
  return k == K::Coop ? "matmul_coop" : k == K::Lanes ? "matmul_lp" + w : k == K::Tiled ? "matmul_tiled" + w
                                                                                          : (f16 ? "matmul_f16w" : "matmul");
}

TEST_P(MatmulVk, MatchesReference) {
  const MatmulCase c = GetParam();
  if (c.kernel == ops::MatmulKernel::Coop && !vk().info().coop_matmul_f16)  // known before running it
    GTEST_SKIP() << "not supported: matmul_coop on " << vk().info().name << " (no usable cooperative matrix)";
  const uint64_t seed = 1000u + c.M * 7919u + c.N * 104729u + c.K;
  SCOPED_TRACE("seed " + std::to_string(seed) + " case " + name(c));
  auto X = random_floats(size_t(c.M) * c.K, seed);
  auto W = random_floats(size_t(c.N) * c.K, seed + 1, -0.5f, 0.5f);
  auto b = random_floats(c.N, seed + 2);
  auto R = random_floats(size_t(c.M) * c.N, seed + 3);

  std::vector<uint16_t> Wh;
  if (c.f16) {
    Wh.resize(W.size());
    for (size_t i = 0; i < W.size(); ++i) Wh[i] = float_to_half(W[i]);
    for (size_t i = 0; i < W.size(); ++i) W[i] = half_to_float(Wh[i]);  // what both sides see
  }
  std::vector<float> ref(size_t(c.M) * c.N);
  ref::Act act = c.gelu ? ref::Act::Gelu : ref::Act::None;
  ref::linear(X.data(), W.data(), c.bias ? b.data() : nullptr, ref.data(), c.M, c.N, c.K, act,
              c.residual ? R.data() : nullptr);

  VkHarness h;
  ops::Linear l;
  l.kernel = c.kernel;
  if (c.ldx) {
    // The same rows, strided and offset in a larger buffer filled with poison around them.
    std::vector<float> wide(c.x_off + size_t(c.M) * c.ldx, std::nanf(""));
    for (int m = 0; m < c.M; ++m)
      std::copy_n(X.begin() + size_t(m) * c.K, c.K, wide.begin() + c.x_off + size_t(m) * c.ldx);
    l.x = h.upload(wide);
    l.x_off = c.x_off;
    l.ldx = c.ldx;
  } else {
    l.x = h.upload(X);
  }
  if (c.f16) {
    std::vector<uint16_t> padded = Wh;
    if (padded.size() % 2) padded.push_back(0);
    l.w = h.upload_bytes(padded.data(), padded.size() * 2);
    l.w_f16 = true;
  } else {
    l.w = h.upload(W);
  }
  if (c.bias) l.b = h.upload(b);
  if (c.residual) l.r = h.upload(R);
  l.y = h.zeros(ref.size());
  l.M = c.M; l.N = c.N; l.K = c.K; l.act = act;
  h.rec.begin();
  ops::linear(h.gpu, l);
  h.rec.submit();
  // A kernel asked for by name: its own shader, not the op's fallback (Auto's cases check those).
  if (c.kernel != ops::MatmulKernel::Auto) HAPTIC_SKIP_UNLESS_RAN(h.rec, matmul_shader(c.kernel, c.f16));
  auto got = h.download(l.y, ref.size());
  // The matrix-unit kernel rounds X to fp16 (relative 2^-11) on the way in: at most
  // 2^-11·Σ|x·w| more per output.
  const bool x_f16 = ops::matmul_family(h.gpu.ctx.info(), c.kernel, c.f16) == ops::MatmulKernel::Coop;

  double worst = 0;
  size_t bad = 0;
  for (int m = 0; m < c.M; ++m)
    for (int n = 0; n < c.N; ++n) {
      double s = 0;
      for (int k = 0; k < c.K; ++k) s += std::abs(double(X[size_t(m) * c.K + k]) * W[size_t(n) * c.K + k]);
      size_t i = size_t(m) * c.N + n;
      double tol = 4 * std::sqrt(double(c.K)) * kU * s + 4 * kU * std::abs(ref[i]) + 1e-30;
      if (x_f16) tol += std::ldexp(s, -11);
      if (c.gelu) tol = tol * 1.5 + 2.4e-7 * std::abs(ref[i]);
      double err = std::abs(double(got[i]) - ref[i]);
      if (!(err <= tol)) ++bad;
      worst = std::max(worst, err / tol);
    }
  std::printf("matmul %s: worst error / tolerance = %.3g\n", name(c).c_str(), worst);
  EXPECT_EQ(bad, 0u) << "worst error / tolerance " << worst;
}

// The released model's shapes (ViT-H on 192 tokens, 8 images = 1536 rows; decoder 8 frames of
// one token, cross-attention keys of 8 × 192 tokens) and sizes that hit every tile edge.
INSTANTIATE_TEST_SUITE_P(
    Shapes, MatmulVk,
    testing::Values(MatmulCase{192, 3840, 1280, true, false, false, false},   // qkv
                    MatmulCase{192, 1280, 1280, true, false, true, false},    // proj + residual
                    MatmulCase{192, 5120, 1280, true, true, false, false},    // fc1 + GELU
                    MatmulCase{192, 1280, 5120, true, false, true, false},    // fc2 + residual
                    MatmulCase{192, 5120, 1280, true, true, false, true},     // fc1, fp16 weights
                    MatmulCase{1536, 1024, 1280, false, false, false, false}, // decoder to_kv
                    MatmulCase{8, 512, 1024, false, false, false, false},     // to_q
                    MatmulCase{8, 1024, 512, true, false, true, false},       // to_out + residual
                    MatmulCase{8, 1024, 1024, true, true, false, true},       // FF1 fp16
                    MatmulCase{1, 1, 1, true, true, true, false},
                    MatmulCase{7, 33, 129, true, false, true, false},
                    MatmulCase{33, 7, 1, false, true, false, false},
                    MatmulCase{129, 65, 33, true, true, true, true},
                    MatmulCase{5, 300, 17, true, false, false, true},
                    MatmulCase{9, 31, 768, true, false, false, false}),
    [](const auto& info) { return name(info.param); });

// Every kernel forced on whatever device runs the tests, so each is checked on lavapipe too:
// the lanes kernel's vec4 path (K % 4 == 0), register blocks partly outside M and N, the
// thin-row blocks (M <= 8), fp16 weights with odd K·N; the tiled kernel's slab edges in M, N
// and K. A case whose kernel the device or the shape rules out (no matrix units; the lanes
// kernel at K odd, or X offset / stride not a multiple of 4) skips as "not supported": the
// fallback it would run is checked by the Auto cases above.
constexpr auto kGeneric = ops::MatmulKernel::Generic;
constexpr auto kLanes = ops::MatmulKernel::Lanes;
constexpr auto kTiled = ops::MatmulKernel::Tiled;
constexpr auto kCoop = ops::MatmulKernel::Coop;  // skipped where the device lacks matrix units
INSTANTIATE_TEST_SUITE_P(
    Kernels, MatmulVk,
    testing::Values(MatmulCase{192, 1280, 1280, true, false, true, false, kLanes},
                    MatmulCase{192, 1280, 1280, true, false, true, false, kTiled},
                    MatmulCase{192, 1280, 1280, true, false, true, false, kGeneric},
                    MatmulCase{37, 300, 516, true, true, true, false, kLanes},
                    MatmulCase{17, 129, 20, false, false, true, true, kLanes},
                    MatmulCase{3, 257, 1028, true, false, false, true, kLanes},
                    MatmulCase{8, 1024, 1024, true, true, false, true, kLanes},
                    MatmulCase{5, 77, 4, true, false, true, false, kLanes},
                    MatmulCase{1, 3, 12, false, true, false, true, kLanes},
                    MatmulCase{7, 33, 129, true, false, true, false, kLanes},
                    MatmulCase{129, 65, 33, true, true, true, true, kLanes},
                    MatmulCase{20, 40, 64, true, false, false, false, kLanes, 2, 68},
                    MatmulCase{20, 40, 64, true, false, false, false, kLanes, 4, 72},
                    MatmulCase{20, 40, 64, true, false, false, false, kTiled, 3, 67},
                    MatmulCase{129, 65, 33, true, true, true, true, kTiled},
                    MatmulCase{1, 1, 1, true, true, true, false, kTiled},
                    MatmulCase{70, 130, 17, false, false, true, false, kTiled},
                    MatmulCase{65, 64, 64, true, false, false, true, kTiled},
                    MatmulCase{5, 300, 17, true, false, false, true, kTiled},
                    MatmulCase{8, 1024, 1024, true, true, false, true, kTiled},
                    MatmulCase{192, 5120, 1280, true, true, false, true, kCoop},
                    MatmulCase{129, 65, 33, true, true, true, true, kCoop},
                    MatmulCase{70, 130, 17, false, false, true, true, kCoop},
                    MatmulCase{1, 3, 12, false, true, false, true, kCoop},
                    MatmulCase{20, 40, 64, true, false, false, true, kCoop, 3, 67}),
    [](const auto& info) { return name(info.param); });

// The matrix-unit kernel only where the probe found what it needs, and only for fp16 weights;
// a device without it runs the tiled kernel in its place.
TEST(MatmulFamily, ChosenPerDevice) {
  using ops::MatmulKernel;
  hvk::DeviceInfo gpu, coop, cpu;
  gpu.type = coop.type = "discrete";
  cpu.type = "cpu";
  cpu.cpu_kernels = true;
  coop.coop_matmul_f16 = true;
  EXPECT_EQ(ops::matmul_family(coop, MatmulKernel::Auto, true), MatmulKernel::Coop);
  EXPECT_EQ(ops::matmul_family(coop, MatmulKernel::Auto, false), MatmulKernel::Tiled);
  EXPECT_EQ(ops::matmul_family(gpu, MatmulKernel::Auto, true), MatmulKernel::Tiled);
  EXPECT_EQ(ops::matmul_family(gpu, MatmulKernel::Coop, true), MatmulKernel::Tiled);
  EXPECT_EQ(ops::matmul_family(cpu, MatmulKernel::Auto, true), MatmulKernel::Lanes);
  EXPECT_EQ(ops::matmul_family(cpu, MatmulKernel::Coop, true), MatmulKernel::Tiled);
  EXPECT_EQ(ops::matmul_family(coop, MatmulKernel::Generic, true), MatmulKernel::Generic);
  // Lavapipe offers no cooperative matrices; the probe must say so rather than guess.
  VkHarness h;
  if (h.gpu.ctx.info().type == "cpu") {
    EXPECT_FALSE(h.gpu.ctx.info().coop_matmul_f16);
  }
}

struct AttnCase {
  int batch, heads, Lq, Lk, dh;
};

// Both kernels on every device, one test each: a workgroup per query row (kernels/attention.comp,
// "generic") and the query blocks of CPU devices (attention_rows.comp, "rows", where dh and the
// strides allow vec4s; "not supported" elsewhere).
class AttentionVk : public testing::TestWithParam<std::tuple<AttnCase, std::string>> {};

TEST_P(AttentionVk, MatchesReference) {
  const AttnCase c = std::get<0>(GetParam());
  // A string, not a const char*: gtest prints a tuple's pointers with their address, and ctest's
  // test names carry that print.
  const char* const kernel = std::get<1>(GetParam()).c_str();
  const uint64_t seed = 77 + c.batch * 13 + c.heads * 101 + c.Lq * 1009 + c.Lk * 7 + c.dh;
  SCOPED_TRACE("seed " + std::to_string(seed));
  const int inner = c.heads * c.dh;
  // Q, K, V interleaved in one (rows, 3·inner) buffer as the ViT's qkv Linear writes them.
  const int ld = 3 * inner;
  auto q = random_floats(size_t(c.batch) * c.Lq * ld, seed, -2.f, 2.f);
  auto kv = random_floats(size_t(c.batch) * c.Lk * ld, seed + 1, -2.f, 2.f);
  const float scale = 1.f / std::sqrt(float(c.dh));
  std::vector<float> ref(size_t(c.batch) * c.Lq * inner);
  ref::attention(q.data(), ld, kv.data() + inner, ld, kv.data() + 2 * inner, ld, ref.data(), inner,
                 c.batch, c.heads, c.Lq, c.Lk, c.dh, scale);

  std::set<std::string> ran;
  auto run = [&](const char* k) {
    EnvGuard env("HAPTIC_ATTENTION_KERNEL", k);
    VkHarness h;
    ops::Attention a;
    a.q = h.upload(q); a.ldq = ld;
    a.k = h.upload(kv); a.k_off = inner; a.ldk = ld;
    a.v = a.k; a.v_off = 2 * inner; a.ldv = ld;
    a.o = h.zeros(ref.size());
    a.batch = c.batch; a.heads = c.heads; a.Lq = c.Lq; a.Lk = c.Lk; a.dh = c.dh; a.scale = scale;
    h.rec.begin();
    ops::attention(h.gpu, a);
    h.rec.submit();
    ran = h.rec.shaders_run();
    return h.download(a.o, ref.size());
  };
  // Outputs are convex combinations of V (|v| ≤ 2); logits of |q·k·scale| ≤ 4·√dh carry the
  // rounding of a dh-term dot product into the weights, so allow 8·√dh·u·max|v|·(1+|logit|max).
  double tol = 8 * std::sqrt(double(c.dh)) * kU * 2.0 * (1 + 4 * std::sqrt(double(c.dh)));
  // A naive double-precision evaluation decides which side is off when they disagree.
  std::vector<float> naive(ref.size());
  for (int s = 0; s < c.batch; ++s)
    for (int hh = 0; hh < c.heads; ++hh)
      for (int i = 0; i < c.Lq; ++i) {
        std::vector<double> l(c.Lk);
        double mx = -1e300, sum = 0;
        for (int j = 0; j < c.Lk; ++j) {
          double d = 0;
          for (int e = 0; e < c.dh; ++e)
            d += double(q[size_t(s * c.Lq + i) * ld + hh * c.dh + e]) *
                 kv[size_t(s * c.Lk + j) * ld + inner + hh * c.dh + e];
          l[j] = d * scale;
          mx = std::max(mx, l[j]);
        }
        for (auto& x : l) sum += (x = std::exp(x - mx));
        for (int e = 0; e < c.dh; ++e) {
          double o = 0;
          for (int j = 0; j < c.Lk; ++j) o += l[j] * kv[size_t(s * c.Lk + j) * ld + 2 * inner + hh * c.dh + e];
          naive[size_t(s * c.Lq + i) * inner + hh * c.dh + e] = float(o / sum);
        }
      }
  EXPECT_LE(max_abs_diff(ref, naive), 1e-5) << "the CPU reference disagrees with a naive evaluation";
  const std::vector<float> got = run(kernel);
  if (!ran.count(std::string(kernel) == "rows" ? "attention_rows" : "attention"))
    GTEST_SKIP() << "not supported: attention " << kernel << " at this shape on " << vk().info().name
                 << " (ran " << joined(ran) << ")";
  double err = max_abs_diff(got, ref);
  std::printf("attention b%d h%d q%d k%d d%d %s: max error %.3g (tolerance %.3g)\n", c.batch,
              c.heads, c.Lq, c.Lk, c.dh, kernel, err, tol);
  EXPECT_LE(err, tol);
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, AttentionVk,
    testing::Combine(
        testing::Values(AttnCase{2, 16, 192, 192, 80},  // ViT-H (2 images)
                        AttnCase{8, 8, 1, 192, 64},     // decoder cross-attention
                        AttnCase{1, 8, 8, 8, 64},       // cross-view over 8 frames
                        AttnCase{3, 3, 5, 7, 10}, AttnCase{1, 1, 1, 1, 1}, AttnCase{2, 5, 33, 129, 17},
                        AttnCase{1, 2, 3, 300, 128}, AttnCase{1, 1, 1, 400, 256},
                        AttnCase{1, 1, 2, 1000, 32},
                        // Query blocks of attention_rows.comp with a short last block: 16 rows
                        // (Lq ≥ 64) and 4 rows per invocation.
                        AttnCase{1, 3, 70, 50, 12}, AttnCase{2, 2, 5, 37, 8}),
        testing::Values(std::string("generic"), std::string("rows"))),
    [](const auto& info) {
      const auto& c = std::get<0>(info.param);
      return "b" + std::to_string(c.batch) + "h" + std::to_string(c.heads) + "q" +
             std::to_string(c.Lq) + "k" + std::to_string(c.Lk) + "d" + std::to_string(c.dh) + "_" +
             std::get<1>(info.param);
    });

// Both kernels on every device, one test each: the workgroup tree (kernels/layernorm.comp,
// "generic") and the subgroup rows of CPU devices (layernorm_rows.comp, "rows", where the shape
// and the subgroup allow; "not supported" elsewhere).
class LayerNormVk : public testing::TestWithParam<std::tuple<std::pair<int, int>, std::string>> {};

TEST_P(LayerNormVk, MatchesReference) {
  const auto [rows, cols] = std::get<0>(GetParam());
  const char* const kernel = std::get<1>(GetParam()).c_str();  // a string param: see AttentionVk
  const uint64_t seed = 5 + rows * 31 + cols;
  SCOPED_TRACE("seed " + std::to_string(seed));
  auto x = random_floats(size_t(rows) * cols, seed, -3.f, 5.f);  // an offset mean on purpose
  auto g = random_floats(cols, seed + 1);
  auto b = random_floats(cols, seed + 2);
  std::vector<float> ref(x.size());
  const float eps = 1e-6f;
  ref::layernorm(x.data(), g.data(), b.data(), ref.data(), rows, cols, eps);
  std::set<std::string> ran;
  {
    EnvGuard env("HAPTIC_LAYERNORM_KERNEL", kernel);
    VkHarness h;
    auto sx = h.upload(x), sg = h.upload(g), sb = h.upload(b), sy = h.zeros(x.size());
    h.rec.begin();
    ops::layernorm(h.gpu, sx, sg, sb, sy, rows, cols, eps);
    h.rec.submit();
    ran = h.rec.shaders_run();
    if (!ran.count(std::string(kernel) == "rows" ? "layernorm_rows" : "layernorm"))
      GTEST_SKIP() << "not supported: layernorm " << kernel << " at " << rows << "x" << cols << " on "
                   << vk().info().name << " (ran " << joined(ran) << ")";
    auto got = h.download(sy, x.size());
    // Normalised values are O(3); mean and variance are sums of `cols` terms: √cols·u relative.
    // (Measured ≤ 5e-7; an unbiased variance, the classic slip, moves 3×5000 by 1.7e-4.)
    double tol = 2 * std::sqrt(double(cols)) * kU * 4.0 + 8 * kU * max_abs(ref);
    double err = max_abs_diff(got, ref);
    std::printf("layernorm %dx%d %s: max error %.3g (tolerance %.3g)\n", rows, cols, kernel, err, tol);
    EXPECT_LE(err, tol);
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, LayerNormVk,
                         testing::Combine(testing::Values(std::pair{192, 1280}, std::pair{8, 1024},
                                                          std::pair{1, 1}, std::pair{7, 33}, std::pair{129, 257},
                                                          std::pair{17, 36}, std::pair{20, 2048},
                                                          std::pair{3, 5000}),
                                          testing::Values(std::string("generic"), std::string("rows"))),
                         [](const auto& info) {
                           const auto rc = std::get<0>(info.param);
                           return std::to_string(rc.first) + "x" + std::to_string(rc.second) + "_" +
                                  std::get<1>(info.param);
                         });

TEST(ElementwiseVk, AddAddRowScale) {
  const int rows = 37, cols = 129;
  auto x = random_floats(size_t(rows) * cols, 11), y = random_floats(x.size(), 12);
  auto v = random_floats(cols, 13);
  VkHarness h;
  auto sx = h.upload(x), sy = h.upload(y), sv = h.upload(v), so = h.zeros(x.size());
  h.rec.begin();
  ops::add(h.gpu, sx, sy, x.size());            // x + y
  ops::add_row(h.gpu, sx, sv, rows, cols);      // + v
  ops::scale(h.gpu, sx, -0.5f, x.size());       // * -0.5
  ops::add_row_to(h.gpu, sx, sv, so, rows, cols);  // out = x + v
  h.rec.submit();
  auto gx = h.download(sx, x.size()), go = h.download(so, x.size());
  std::vector<float> rx = x, ro(x.size());
  ref::add(rx.data(), y.data(), rx.size());
  ref::add_row(rx.data(), v.data(), rows, cols);
  for (auto& e : rx) e *= -0.5f;
  for (size_t i = 0; i < ro.size(); ++i) ro[i] = rx[i] + v[i % cols];
  EXPECT_EQ(max_abs_diff(gx, rx), 0.0);  // the same float operations in the same order
  EXPECT_EQ(max_abs_diff(go, ro), 0.0);
  EXPECT_EQ(h.rec.barrier_count(), 3u);  // each op reads what the previous one wrote
}

struct PatchCase {
  int N, C, patch, pad, H, Wfull, col0, Wc;
};

class PatchEmbedVk : public testing::TestWithParam<PatchCase> {};

TEST_P(PatchEmbedVk, MatchesReference) {
  const PatchCase c = GetParam();
  const uint64_t seed = 99 + c.N * 3 + c.C;
  SCOPED_TRACE("seed " + std::to_string(seed));
  auto img = random_floats(size_t(c.N) * 3 * c.H * c.Wfull, seed, -2.f, 2.f);
  const int kk = 3 * c.patch * c.patch;
  auto w = random_floats(size_t(c.C) * kk, seed + 1, -0.1f, 0.1f);
  auto b = random_floats(c.C, seed + 2);
  ops::PatchEmbed a;
  a.N = c.N; a.H = c.H; a.Wfull = c.Wfull; a.col0 = c.col0; a.Wc = c.Wc; a.pad = c.pad;
  a.patch = c.patch; a.C = c.C;
  const int tokens = a.gh() * a.gw();
  std::vector<float> ref(size_t(c.N) * tokens * c.C);
  ref::patch_embed(img.data(), c.N, c.H, c.Wfull, c.col0, c.Wc, c.pad, c.patch, w.data(), b.data(),
                   c.C, ref.data());
  VkHarness h;
  a.img = h.upload(img);
  a.cols = h.zeros(size_t(c.N) * tokens * kk);
  a.w = h.upload(w);
  a.b = h.upload(b);
  a.out = h.zeros(ref.size());
  h.rec.begin();
  ops::patch_embed(h.gpu, a);
  h.rec.submit();
  auto got = h.download(a.out, ref.size());
  double tol = 4 * std::sqrt(double(kk)) * kU * (kk * 2.0 * 0.1) + 8 * kU * max_abs(ref);
  double err = max_abs_diff(got, ref);
  std::printf("patch_embed N%d C%d: max error %.3g (tolerance %.3g)\n", c.N, c.C, err, tol);
  EXPECT_LE(err, tol);
}

INSTANTIATE_TEST_SUITE_P(Shapes, PatchEmbedVk,
                         testing::Values(PatchCase{2, 1280, 16, 2, 256, 256, 32, 192},  // ViT-H
                                         PatchCase{1, 7, 16, 2, 256, 256, 32, 192},
                                         PatchCase{3, 5, 4, 1, 9, 13, 2, 10},
                                         PatchCase{1, 3, 3, 0, 7, 7, 0, 7}),
                         [](const auto& info) {
                           const auto& c = info.param;
                           return "N" + std::to_string(c.N) + "C" + std::to_string(c.C) + "p" +
                                  std::to_string(c.patch) + "pad" + std::to_string(c.pad);
                         });

TEST(Rot6dVk, MatchesReference) {
  const int rows = 13, per_row = 16, lda = 96 + 5;  // a row wider than its 16 sets
  auto a = random_floats(size_t(rows) * lda, 21, -2.f, 2.f);
  std::vector<float> packed(size_t(rows) * per_row * 6);
  for (int r = 0; r < rows; ++r)
    for (int j = 0; j < per_row * 6; ++j) packed[size_t(r) * per_row * 6 + j] = a[size_t(r) * lda + j];
  std::vector<float> ref(size_t(rows) * per_row * 9);
  ref::rot6d_to_matrix(packed.data(), ref.data(), int64_t(rows) * per_row);
  VkHarness h;
  auto sa = h.upload(a), sr = h.zeros(ref.size());
  h.rec.begin();
  ops::rot6d(h.gpu, sa, sr, rows * per_row, per_row, lda);
  h.rec.submit();
  auto got = h.download(sr, ref.size());
  // Unit vectors from a norm, a projection and a cross product: a few ulp of 1.
  double err = max_abs_diff(got, ref);
  std::printf("rot6d: max error %.3g\n", err);
  EXPECT_LE(err, 64 * kU);
}

}  // namespace
}  // namespace haptic::test
