// Every detector kernel on Vulkan (model/ops/detector_ops.h) against its CPU twin with TFLite
// semantics (model/ref/conv_ref.h), on the four MediaPipe Hands graphs' real shapes at batch 1
// (DETECTOR.md §2) and on odd sizes: H, W and C not multiples of any tile or of 4, stride 2 on
// odd sizes (TFLite SAME's extra bottom/right row and column), VALID, batch 2. Weights are fp16
// on the device; both sides see the same widened halves. Seeds are fixed and printed.
//
// Tolerances (u = 2^-24). A convolution output is a float32 sum of K = KH·KW·I products
// (fewer at padded borders) summed in another order on each side; as in test_ops_vk.cpp, we
// allow 4·√K·u·S with S = Σ|x·w| over the taps in bounds (computed by the twin itself on |x|
// and |w|), plus 4 ulp of the result for the bias, and the epilogue's own roundings: a residual
// add adds 2u·(|v| + |r|), a PReLU multiplies the error by at most max(1, |alpha|) and adds
// 1 ulp. ReLU/ReLU6 are 1-Lipschitz and exact. Elementwise ops that round once on both sides
// (ADD, PRELU, PAD, MAX_POOL, concatenation) must match exactly. Bilinear resize sums four
// weighted taps in the same formula: 8u·Σ|w·x| (weights rounded too). MEAN: 4·√(HW)·u·Σ|x|/HW
// plus 2 ulp. LOGISTIC: GLSL's exp is within (3 + 2|x|) ulp (Vulkan's precision rule), which
// moves σ(x) by at most σ(1 − σ)·(3 + 2|x|)·2^-23, plus 4 ulp for the add and divide.
#include "tests/vk_harness.h"

#include "model/io/array.h"
#include "model/ops/detector_ops.h"
#include "model/ref/conv_ref.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace haptic::test {
namespace {

using tflite::Activation;
using tflite::Padding;
constexpr double kU = 5.9604644775390625e-8;  // 2^-24

// Random weights rounded to fp16: `h` goes to the device (padded to whole uints), `f` is what
// both sides compute with.
struct HalfWeights {
  std::vector<uint16_t> h;
  std::vector<float> f;
};
HalfWeights halves(size_t n, uint64_t seed, float scale) {
  HalfWeights w;
  w.f = random_floats(n, seed, -scale, scale);
  w.h.resize(n + (n & 1), 0);
  for (size_t i = 0; i < n; ++i) {
    w.h[i] = float_to_half(w.f[i]);
    w.f[i] = half_to_float(w.h[i]);
  }
  return w;
}
hvk::Slice upload_halves(VkHarness& h, const HalfWeights& w) {
  return h.upload_bytes(w.h.data(), w.h.size() * sizeof(uint16_t));
}

std::vector<float> absv(std::vector<float> v) {
  for (float& x : v) x = std::abs(x);
  return v;
}

ref::Nhwc out_shape(ref::Nhwc xs, int c, const ref::Window& w) {
  return {xs.n, ref::tflite_axis(xs.h, w.kh, w.stride_h, w.padding).out,
          ref::tflite_axis(xs.w, w.kw, w.stride_w, w.padding).out, c};
}

const char* act_name(Activation a) {
  return a == Activation::None ? "" : a == Activation::Relu ? "_relu" : "_relu6";
}

// ---------------------------------------------------------------------------------------------
// CONV_2D and DEPTHWISE_CONV_2D with every epilogue.

struct ConvCase {
  const char* what;
  bool depthwise;
  ref::Nhwc xs;
  int o;  // output channels (depthwise: ignored)
  int k, stride;
  Padding padding;
  Activation act = Activation::None;
  bool bias = true, res = false, prelu = false;
  Activation res_act = Activation::None;
  ops::ConvKernel kernel = ops::ConvKernel::Auto;
};

std::string name(const ConvCase& c) {
  static const char* kernels[] = {"", "_lanes", "_tiled"};
  auto d = [](ref::Nhwc s) {
    return std::to_string(s.n) + "x" + std::to_string(s.h) + "x" + std::to_string(s.w) + "x" +
           std::to_string(s.c);
  };
  return std::string(c.what) + "_" + d(c.xs) + (c.depthwise ? "_dw" : "_o" + std::to_string(c.o)) +
         "_k" + std::to_string(c.k) + "s" + std::to_string(c.stride) +
         (c.padding == Padding::Same ? "_same" : "_valid") + act_name(c.act) + (c.bias ? "_b" : "") +
         (c.res ? std::string("_res") + act_name(c.res_act) : "") + (c.prelu ? "_prelu" : "") +
         kernels[static_cast<int>(c.kernel)];
}

class ConvVk : public testing::TestWithParam<ConvCase> {};

TEST_P(ConvVk, MatchesReference) {
  const ConvCase c = GetParam();
  const ref::Nhwc xs = c.xs;
  const int O = c.depthwise ? xs.c : c.o;
  const ref::Window win{c.k, c.k, c.stride, c.stride, c.padding, c.act};
  const ref::Nhwc ys = out_shape(xs, O, win);
  const uint64_t seed = 7000u + xs.h * 131u + xs.c * 7u + O * 31u + c.k * 3u + c.stride;
  SCOPED_TRACE("seed " + std::to_string(seed) + " case " + name(c));

  const size_t wn = c.depthwise ? size_t(c.k) * c.k * O : size_t(O) * c.k * c.k * xs.c;
  auto x = random_floats(xs.size(), seed, -1.f, 1.f);
  // Weights of the models' magnitude (He-like, so activations stay O(1)).
  const HalfWeights w = halves(wn, seed + 1, float(std::sqrt(3.0 / (c.depthwise ? c.k * c.k : c.k * c.k * xs.c))));
  auto bias = random_floats(O, seed + 2, -0.5f, 0.5f);
  auto res = random_floats(ys.size(), seed + 3, -1.f, 1.f);
  auto alpha = random_floats(O, seed + 4, -0.3f, 1.2f);

  // The twin: the conv with its activation, then ADD, then PRELU, each a separate op.
  std::vector<float> ref(ys.size()), sum_abs(ys.size());
  const auto conv = c.depthwise ? ref::depthwise_conv2d : ref::conv2d;
  conv(x.data(), xs, w.f.data(), c.bias ? bias.data() : nullptr, ref.data(), ys, win);
  std::vector<float> pre = ref;  // after the conv's activation
  ref::Window plain = win;
  plain.act = Activation::None;
  const auto ax = absv(x), aw = absv(w.f);
  conv(ax.data(), xs, aw.data(), nullptr, sum_abs.data(), ys, plain);
  if (c.res) ref::add(pre.data(), res.data(), ref.data(), ref.size(), c.res_act);
  if (c.prelu) {
    std::vector<float> t = ref;
    ref::prelu(t.data(), alpha.data(), ref.data(), ys.size() / O, O);
  }

  VkHarness h;
  const hvk::Slice xd = h.upload(x), wd = upload_halves(h, w), yd = h.zeros(ys.size());
  ops::Epilogue ep;
  ep.act = c.act;
  if (c.bias) ep.bias = h.upload(bias);
  if (c.res) ep.res = h.upload(res), ep.res_act = c.res_act;
  if (c.prelu) ep.alpha = h.upload(alpha);
  h.rec.begin();
  if (c.depthwise)
    ops::depthwise_conv2d(h.gpu, {xd, xs, wd, yd, ys, win, ep, c.kernel});
  else
    ops::conv2d(h.gpu, {xd, xs, wd, yd, ys, win, ep, c.kernel});
  h.rec.submit();
  // A conv kernel asked for by name: its own shader, not the op's fallback (depthwise has one
  // shader, shaped per kernel).
  if (!c.depthwise && c.kernel == ops::ConvKernel::Tiled) HAPTIC_SKIP_UNLESS_RAN(h.rec, "conv2d_tiled");
  if (!c.depthwise && c.kernel == ops::ConvKernel::Lanes)
    HAPTIC_SKIP_UNLESS_RAN(h.rec, xs.c % 4 == 0 ? "conv2d_lp_v4" : "conv2d_lp");
  const auto got = h.download(yd, ys.size());

  const double K = c.depthwise ? c.k * c.k : double(c.k) * c.k * xs.c;
  double worst = 0;
  size_t bad = 0;
  for (size_t i = 0; i < ys.size(); ++i) {
    const int o = int(i % O);
    double tol = 4 * std::sqrt(K) * kU * sum_abs[i] + 4 * kU * (std::abs(pre[i]) + std::abs(bias[o])) + 1e-30;
    if (c.res) tol += 2 * kU * (std::abs(pre[i]) + std::abs(res[i]));
    if (c.prelu) tol = tol * std::max(1.0, double(std::abs(alpha[o]))) + kU * std::abs(ref[i]);
    const double err = std::abs(double(got[i]) - ref[i]);
    if (!(err <= tol)) ++bad;
    worst = std::max(worst, err / tol);
  }
  std::printf("%s: worst error / tolerance = %.3g\n", name(c).c_str(), worst);
  EXPECT_EQ(bad, 0u) << "worst error / tolerance " << worst;
}

constexpr auto kSame = Padding::Same;
constexpr auto kValid = Padding::Valid;
constexpr auto kR6 = Activation::Relu6;
constexpr auto kNone = Activation::None;
constexpr auto kLanes = ops::ConvKernel::Lanes;
constexpr auto kTiled = ops::ConvKernel::Tiled;

// Palm detection (full and lite): the stem, 1×1 convs of the residual and down blocks with the
// ADD and PRELU fused, the FPN's 1×1s and the heads; depthwise 5×5 s1 and s2 at every stage.
INSTANTIATE_TEST_SUITE_P(
    Palm, ConvVk,
    testing::Values(
        ConvCase{"stem", false, {1, 192, 192, 3}, 32, 5, 2, kSame, kNone, true, false, true},
        ConvCase{"pw96", false, {1, 96, 96, 32}, 32, 1, 1, kValid, kNone, true, true, true},
        ConvCase{"down48", false, {1, 48, 48, 32}, 64, 1, 1, kValid, kNone, true, true, true},
        ConvCase{"pw24", false, {1, 24, 24, 128}, 128, 1, 1, kValid, kNone, true, true, true},
        ConvCase{"pw12", false, {1, 12, 12, 256}, 256, 1, 1, kValid, kNone, true, true, true},
        ConvCase{"pw6", false, {1, 6, 6, 256}, 256, 1, 1, kValid, kNone, true, true, true},
        ConvCase{"fpn12", false, {1, 12, 12, 256}, 256, 1, 1, kValid, kNone, true, false, true},
        ConvCase{"fpn24", false, {1, 24, 24, 256}, 128, 1, 1, kValid, kNone, true, false, true},
        ConvCase{"head12cls", false, {1, 12, 12, 256}, 6, 1, 1, kSame},
        ConvCase{"head12reg", false, {1, 12, 12, 256}, 108, 1, 1, kSame},
        ConvCase{"head24cls", false, {1, 24, 24, 128}, 2, 1, 1, kSame},
        ConvCase{"head24reg", false, {1, 24, 24, 128}, 36, 1, 1, kSame},
        ConvCase{"dw96", true, {1, 96, 96, 32}, 0, 5, 1, kSame},
        ConvCase{"dw48", true, {1, 48, 48, 64}, 0, 5, 1, kSame},
        ConvCase{"dw24", true, {1, 24, 24, 128}, 0, 5, 1, kSame},
        ConvCase{"dw12", true, {1, 12, 12, 256}, 0, 5, 1, kSame},
        ConvCase{"dw6", true, {1, 6, 6, 256}, 0, 5, 1, kSame},
        ConvCase{"dw96s2", true, {1, 96, 96, 32}, 0, 5, 2, kSame},
        ConvCase{"dw48s2", true, {1, 48, 48, 64}, 0, 5, 2, kSame},
        ConvCase{"dw24s2", true, {1, 24, 24, 128}, 0, 5, 2, kSame},
        ConvCase{"dw12s2", true, {1, 12, 12, 256}, 0, 5, 2, kSame}),
    [](const auto& info) { return name(info.param); });

// Hand landmarks (MobileNetV2-like): the ReLU6 stem, 1×1 expand (ReLU6) and project (+ ADD)
// up to 1152 channels at 7×7, depthwise 3×3 / 5×5 s1 / s2 with ReLU6.
INSTANTIATE_TEST_SUITE_P(
    Landmark, ConvVk,
    testing::Values(
        ConvCase{"stem", false, {1, 224, 224, 3}, 24, 3, 2, kSame, kR6},
        ConvCase{"expand112", false, {1, 112, 112, 24}, 64, 1, 1, kValid, kR6},
        ConvCase{"project56", false, {1, 56, 56, 144}, 24, 1, 1, kValid, kNone, true, true},
        ConvCase{"expand7", false, {1, 7, 7, 192}, 1152, 1, 1, kValid, kR6},
        ConvCase{"project7", false, {1, 7, 7, 1152}, 192, 1, 1, kValid, kNone, true, true},
        ConvCase{"dw112s2", true, {1, 112, 112, 64}, 0, 3, 2, kSame, kR6},
        ConvCase{"dw56", true, {1, 56, 56, 144}, 0, 3, 1, kSame, kR6},
        ConvCase{"dw28s2", true, {1, 56, 56, 144}, 0, 5, 2, kSame, kR6},
        ConvCase{"dw14", true, {1, 14, 14, 480}, 0, 5, 1, kSame, kR6},
        ConvCase{"dw7", true, {1, 7, 7, 1152}, 0, 5, 1, kSame, kR6},
        ConvCase{"dw7k3", true, {1, 7, 7, 1152}, 0, 3, 1, kSame, kR6}),
    [](const auto& info) { return name(info.param); });

// Odd sizes: C % 4 != 0 (the scalar variants), H and W not multiples of any tile or block,
// stride 2 on odd sizes, VALID with a remainder, batch 2, no bias, ReLU after a residual, and
// the GPU kernels forced (they run on lavapipe too: the tiled conv, the one-pixel depthwise)
// on real and odd shapes.
INSTANTIATE_TEST_SUITE_P(
    Odd, ConvVk,
    testing::Values(
        ConvCase{"odd", false, {1, 13, 11, 5}, 7, 3, 2, kSame, kR6},
        ConvCase{"odd", false, {2, 9, 7, 6}, 13, 5, 1, kSame, kNone, false, true, true},
        ConvCase{"odd", false, {1, 5, 3, 7}, 9, 1, 1, kValid, kNone, true, true, false, Activation::Relu},
        ConvCase{"odd", false, {1, 10, 9, 8}, 12, 3, 2, kValid, Activation::Relu},
        ConvCase{"odd", false, {1, 11, 13, 12}, 130, 5, 2, kSame, kNone, true, false, true},
        ConvCase{"odd", false, {2, 3, 5, 20}, 3, 1, 1, kSame, kR6, true, true, true},
        ConvCase{"odd", false, {1, 13, 11, 5}, 7, 3, 2, kSame, kR6, true, false, false, kNone, kTiled},
        ConvCase{"odd", false, {2, 9, 7, 6}, 13, 5, 1, kSame, kNone, false, true, true, kNone, kTiled},
        ConvCase{"odd", false, {1, 11, 13, 12}, 130, 5, 2, kSame, kNone, true, false, true, kNone, kTiled},
        ConvCase{"odd", false, {1, 10, 9, 8}, 12, 3, 2, kValid, Activation::Relu, true, false, false, kNone, kTiled},
        ConvCase{"odd", false, {1, 13, 11, 5}, 7, 3, 2, kSame, kR6, true, false, false, kNone, kLanes},
        ConvCase{"stem", false, {1, 192, 192, 3}, 32, 5, 2, kSame, kNone, true, false, true, kNone, kTiled},
        ConvCase{"pw12", false, {1, 12, 12, 256}, 256, 1, 1, kValid, kNone, true, true, true, kNone, kTiled},
        ConvCase{"expand7", false, {1, 7, 7, 192}, 1152, 1, 1, kValid, kR6, true, false, false, kNone, kTiled},
        ConvCase{"odd", true, {1, 13, 11, 6}, 0, 3, 2, kSame, kR6},
        ConvCase{"odd", true, {1, 7, 9, 12}, 0, 5, 2, kSame, kNone, true, true, true},
        ConvCase{"odd", true, {2, 5, 17, 3}, 0, 5, 1, kSame, kNone, false},
        ConvCase{"odd", true, {1, 9, 10, 20}, 0, 3, 2, kValid, Activation::Relu},
        ConvCase{"odd", true, {1, 1, 1, 4}, 0, 5, 1, kSame, kR6, true, false, true},
        ConvCase{"odd", true, {1, 13, 11, 6}, 0, 3, 2, kSame, kR6, true, false, false, kNone, kTiled},
        ConvCase{"odd", true, {1, 7, 9, 12}, 0, 5, 2, kSame, kNone, true, true, true, kNone, kTiled},
        ConvCase{"odd", true, {2, 5, 17, 3}, 0, 5, 1, kSame, kNone, false, false, false, kNone, kTiled},
        ConvCase{"dw12", true, {1, 12, 12, 256}, 0, 5, 1, kSame, kNone, true, false, false, kNone, kTiled},
        ConvCase{"dw112s2", true, {1, 112, 112, 64}, 0, 3, 2, kSame, kR6, true, false, false, kNone, kTiled}),
    [](const auto& info) { return name(info.param); });

// ---------------------------------------------------------------------------------------------
// The other operators.

TEST(DetectorOpsVk, PreluAddActivationMatchExactly) {
  // Real: the palm's PRELU at 96×96×32 and ADD at 48×48×64; odd: 7 channels, 1001 elements.
  for (auto [pixels, c] : {std::pair{96 * 96, 32}, {48 * 48, 64}, {143, 7}, {1, 1}}) {
    const size_t n = size_t(pixels) * c;
    const uint64_t seed = 8100u + n;
    SCOPED_TRACE("seed " + std::to_string(seed) + " pixels " + std::to_string(pixels) + " c " + std::to_string(c));
    auto x = random_floats(n, seed, -8.f, 8.f), b = random_floats(n, seed + 1, -8.f, 8.f);
    auto alpha = random_floats(c, seed + 2, -0.5f, 1.5f);
    std::vector<float> r_prelu(n), r_add(n), r_relu6(n);
    ref::prelu(x.data(), alpha.data(), r_prelu.data(), pixels, c);
    ref::add(x.data(), b.data(), r_add.data(), n, Activation::Relu6);
    std::vector<float> zero(n, 0.f);
    ref::add(x.data(), zero.data(), r_relu6.data(), n, Activation::Relu6);
    VkHarness h;
    auto xd = h.upload(x), bd = h.upload(b), ad = h.upload(alpha);
    auto y1 = h.zeros(n), y2 = h.zeros(n), y3 = h.zeros(n);
    h.rec.begin();
    ops::prelu(h.gpu, xd, ad, y1, pixels, c);
    ops::add_act(h.gpu, xd, bd, y2, n, Activation::Relu6);
    ops::activation(h.gpu, xd, y3, n, Activation::Relu6);
    h.rec.submit();
    EXPECT_EQ(max_abs_diff(h.download(y1, n), r_prelu), 0.0);
    EXPECT_EQ(max_abs_diff(h.download(y2, n), r_add), 0.0);
    EXPECT_EQ(max_abs_diff(h.download(y3, n), r_relu6), 0.0);
  }
}

TEST(DetectorOpsVk, LogisticWithinExpPrecision) {
  // The landmark model's presence and handedness (1 value each) and a range of logits.
  for (size_t n : {size_t(1), size_t(4099)}) {
    auto x = random_floats(n, 8200 + n, -20.f, 20.f);
    std::vector<float> r(n);
    ref::logistic(x.data(), r.data(), n);
    VkHarness h;
    auto xd = h.upload(x), yd = h.zeros(n);
    h.rec.begin();
    ops::logistic(h.gpu, xd, yd, n);
    h.rec.submit();
    auto got = h.download(yd, n);
    for (size_t i = 0; i < n; ++i) {
      const double s = r[i], tol = s * (1 - s) * (3 + 2 * std::abs(x[i])) * 2 * kU + 4 * kU * s + 1e-30;
      ASSERT_LE(std::abs(got[i] - r[i]), tol) << "x " << x[i];
    }
  }
}

TEST(DetectorOpsVk, MaxPoolMatchesExactly) {
  // Palm: 2×2 s2 SAME on even inputs (no padding) at every down block; lite landmark: 2×2
  // VALID; odd sizes with SAME's bottom/right padding, 3×3 windows, C % 4 != 0, batch 2.
  struct Case { ref::Nhwc xs; int k, s; Padding p; };
  for (const Case& c : {Case{{1, 96, 96, 32}, 2, 2, kSame}, Case{{1, 48, 48, 64}, 2, 2, kSame},
                        Case{{1, 24, 24, 128}, 2, 2, kSame}, Case{{1, 12, 12, 256}, 2, 2, kSame},
                        Case{{1, 56, 56, 24}, 2, 2, kValid}, Case{{2, 7, 9, 5}, 2, 2, kSame},
                        Case{{1, 7, 7, 6}, 2, 2, kValid}, Case{{1, 9, 8, 3}, 3, 2, kSame}}) {
    const ref::Window win{c.k, c.k, c.s, c.s, c.p, Activation::None};
    const ref::Nhwc ys = out_shape(c.xs, c.xs.c, win);
    const uint64_t seed = 8300u + c.xs.size();
    SCOPED_TRACE("seed " + std::to_string(seed) + " " + std::to_string(c.xs.h) + "x" + std::to_string(c.xs.w) + "x" + std::to_string(c.xs.c));
    auto x = random_floats(c.xs.size(), seed);
    std::vector<float> r(ys.size());
    ref::max_pool2d(x.data(), c.xs, r.data(), ys, win);
    VkHarness h;
    auto xd = h.upload(x), yd = h.zeros(ys.size());
    h.rec.begin();
    ops::max_pool2d(h.gpu, xd, c.xs, yd, ys, win);
    h.rec.submit();
    EXPECT_EQ(max_abs_diff(h.download(yd, ys.size()), r), 0.0);
  }
}

TEST(DetectorOpsVk, PadMatchesExactly) {
  // The palm's channel pads 32→64 at 48², 64→128 at 24², 128→256 at 12²; odd: every axis
  // padded, channels not multiples of 4.
  struct Case { ref::Nhwc xs; int pads[4][2]; };
  for (const Case& c : {Case{{1, 48, 48, 32}, {{0, 0}, {0, 0}, {0, 0}, {0, 32}}},
                        Case{{1, 24, 24, 64}, {{0, 0}, {0, 0}, {0, 0}, {0, 64}}},
                        Case{{1, 12, 12, 128}, {{0, 0}, {0, 0}, {0, 0}, {0, 128}}},
                        Case{{2, 3, 5, 3}, {{1, 0}, {2, 1}, {0, 3}, {1, 2}}},
                        Case{{1, 4, 4, 8}, {{0, 0}, {1, 1}, {1, 1}, {4, 4}}}}) {
    const ref::Nhwc ys{c.xs.n + c.pads[0][0] + c.pads[0][1], c.xs.h + c.pads[1][0] + c.pads[1][1],
                       c.xs.w + c.pads[2][0] + c.pads[2][1], c.xs.c + c.pads[3][0] + c.pads[3][1]};
    auto x = random_floats(c.xs.size(), 8400 + c.xs.size());
    std::vector<float> r(ys.size());
    ref::pad(x.data(), c.xs, r.data(), ys, c.pads);
    VkHarness h;
    auto xd = h.upload(x), yd = h.upload(std::vector<float>(ys.size(), std::nanf("")));
    h.rec.begin();
    ops::pad(h.gpu, xd, c.xs, yd, ys, c.pads);
    h.rec.submit();
    EXPECT_EQ(max_abs_diff(h.download(yd, ys.size()), r), 0.0) << ys.h << "x" << ys.w << "x" << ys.c;
  }
}

TEST(DetectorOpsVk, ResizeBilinearWithinRounding) {
  // The palm FPN's 6→12 and 12→24 at 256 channels (half-pixel centres); odd sizes up and down,
  // C % 4 != 0, align_corners, the legacy mode (neither flag), batch 2.
  struct Case { ref::Nhwc xs; int oh, ow; bool align, half; };
  for (const Case& c : {Case{{1, 6, 6, 256}, 12, 12, false, true}, Case{{1, 12, 12, 256}, 24, 24, false, true},
                        Case{{2, 5, 7, 6}, 11, 3, false, true}, Case{{1, 5, 7, 6}, 11, 3, true, false},
                        Case{{1, 9, 4, 4}, 4, 9, false, false}, Case{{1, 1, 3, 5}, 2, 5, true, false}}) {
    const ref::Nhwc ys{c.xs.n, c.oh, c.ow, c.xs.c};
    SCOPED_TRACE(std::to_string(c.xs.h) + "x" + std::to_string(c.xs.w) + " -> " + std::to_string(c.oh) +
                 "x" + std::to_string(c.ow) + (c.align ? " align" : "") + (c.half ? " half" : ""));
    auto x = random_floats(c.xs.size(), 8500 + c.xs.size());
    std::vector<float> r(ys.size()), s(ys.size());
    ref::resize_bilinear(x.data(), c.xs, r.data(), ys, c.align, c.half);
    const auto ax = absv(x);
    ref::resize_bilinear(ax.data(), c.xs, s.data(), ys, c.align, c.half);
    VkHarness h;
    auto xd = h.upload(x), yd = h.zeros(ys.size());
    h.rec.begin();
    ops::resize_bilinear(h.gpu, xd, c.xs, yd, ys, c.align, c.half);
    h.rec.submit();
    auto got = h.download(yd, ys.size());
    // s bounds Σ|w·x| from above when weights are in [0, 1]; outside (an edge's negative
    // extrapolation cannot happen: TFLite's clamped weights stay in [0, 1]).
    for (size_t i = 0; i < ys.size(); ++i) ASSERT_LE(std::abs(got[i] - r[i]), 8 * kU * s[i] + 1e-30) << i;
  }
}

TEST(DetectorOpsVk, MeanWithinRounding) {
  // The landmark head: 7×7×1152 (full), 7×7×672 (lite); odd: 5×3×7, batch 2.
  for (ref::Nhwc xs : {ref::Nhwc{1, 7, 7, 1152}, ref::Nhwc{1, 7, 7, 672}, ref::Nhwc{2, 5, 3, 7}}) {
    auto x = random_floats(xs.size(), 8600 + xs.size(), -3.f, 6.f);
    std::vector<float> r(size_t(xs.n) * xs.c), s(r.size());
    ref::mean_hw(x.data(), xs, r.data());
    const auto ax = absv(x);
    ref::mean_hw(ax.data(), xs, s.data());
    VkHarness h;
    auto xd = h.upload(x), yd = h.zeros(r.size());
    h.rec.begin();
    ops::mean_hw(h.gpu, xd, xs, yd);
    h.rec.submit();
    auto got = h.download(yd, r.size());
    const double hw = xs.h * xs.w;
    for (size_t i = 0; i < r.size(); ++i)
      ASSERT_LE(std::abs(got[i] - r[i]), 4 * std::sqrt(hw) * kU * s[i] + 2 * kU * std::abs(r[i]) + 1e-30) << i;
  }
}

TEST(DetectorOpsVk, ConcatMatchesExactly) {
  // The palm's outputs: [1152, 18] and [864, 18] rows joined on axis 1 (outer 1), the scores
  // [1152, 1] + [864, 1]; odd: outer 3 with inner 5 and 2 (the scalar variant).
  struct Case { size_t outer; std::vector<size_t> inner; };
  for (const Case& c : {Case{1, {1152 * 18, 864 * 18}}, Case{1, {1152, 864}}, Case{3, {5, 2, 4}}, Case{2, {8, 4}}}) {
    size_t total = 0;
    for (size_t n : c.inner) total += n;
    std::vector<std::vector<float>> xs;
    std::vector<const float*> ptrs;
    for (size_t k = 0; k < c.inner.size(); ++k) {
      xs.push_back(random_floats(c.outer * c.inner[k], 8700 + k + total));
      ptrs.push_back(xs.back().data());
    }
    for (size_t k = 0; k < c.inner.size(); ++k) ptrs[k] = xs[k].data();
    std::vector<float> r(c.outer * total);
    ref::concat(ptrs.data(), c.inner.data(), int(c.inner.size()), c.outer, r.data());
    VkHarness h;
    auto yd = h.upload(std::vector<float>(r.size(), std::nanf("")));
    std::vector<hvk::Slice> xd;
    for (auto& v : xs) xd.push_back(h.upload(v));
    h.rec.begin();
    size_t off = 0;
    for (size_t k = 0; k < c.inner.size(); ++k) {
      ops::concat_part(h.gpu, xd[k], c.outer, c.inner[k], yd, total, off);
      off += c.inner[k];
    }
    h.rec.submit();
    EXPECT_EQ(max_abs_diff(h.download(yd, r.size()), r), 0.0) << "outer " << c.outer << " total " << total;
  }
}

TEST(DetectorOpsVk, FullyConnectedOnLinear) {
  // The landmark head's four FULLY_CONNECTED (1152 → 63, 1, 1, 63; lite 672) run on ops::linear
  // with fp16 weights; tolerance as test_ops_vk.cpp's matmuls (4·√K·u·Σ|x·w| + 4 ulp).
  for (auto [rows, in, out] : {std::tuple{1, 1152, 63}, {1, 1152, 1}, {2, 672, 63}, {3, 13, 5}}) {
    const uint64_t seed = 8800u + in + out;
    SCOPED_TRACE("seed " + std::to_string(seed));
    auto x = random_floats(size_t(rows) * in, seed, -1.f, 6.f);
    const HalfWeights w = halves(size_t(out) * in, seed + 1, 0.1f);
    auto b = random_floats(out, seed + 2);
    std::vector<float> r(size_t(rows) * out), s(r.size());
    ref::fully_connected(x.data(), rows, in, w.f.data(), b.data(), r.data(), out, Activation::None);
    const auto ax = absv(x), aw = absv(w.f);
    ref::fully_connected(ax.data(), rows, in, aw.data(), nullptr, s.data(), out, Activation::None);
    VkHarness h;
    ops::Linear l;
    l.x = h.upload(x);
    l.w = upload_halves(h, w);
    l.w_f16 = true;
    l.b = h.upload(b);
    l.y = h.zeros(r.size());
    l.M = rows; l.N = out; l.K = in;
    h.rec.begin();
    ops::linear(h.gpu, l);
    h.rec.submit();
    auto got = h.download(l.y, r.size());
    for (size_t i = 0; i < r.size(); ++i)
      ASSERT_LE(std::abs(got[i] - r[i]), 4 * std::sqrt(double(in)) * kU * s[i] + 4 * kU * std::abs(r[i]) + 1e-30) << i;
  }
}

TEST(DetectorOpsVk, BadShapesAreRefused) {
  VkHarness h;
  auto x = h.zeros(5 * 5 * 4), w = h.zeros(64), y = h.zeros(25 * 4);
  const ref::Window win{3, 3, 2, 2, Padding::Same, Activation::None};
  h.rec.begin();
  // 5×5 s2 SAME gives 3×3, not 5×5.
  EXPECT_THROW(ops::conv2d(h.gpu, {x, {1, 5, 5, 4}, w, y, {1, 5, 5, 4}, win, {}}), std::invalid_argument);
  // A filter buffer too small for 4×3×3×4 halves.
  EXPECT_THROW(ops::conv2d(h.gpu, {x, {1, 5, 5, 4}, w, y, {1, 3, 3, 4}, win, {}}), std::invalid_argument);
  EXPECT_THROW(ops::depthwise_conv2d(h.gpu, {x, {1, 5, 5, 4}, w, y, {1, 3, 3, 2}, win, {}}), std::invalid_argument);
  h.rec.submit();
}

}  // namespace
}  // namespace haptic::test
