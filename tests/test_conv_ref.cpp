// The detector's plain CPU operators (model/ref/conv_ref.h) against computations written here
// independently: every padded op is checked by padding the input explicitly (zeros, or −∞ for
// max-pool) with the padding derived from the output size, then running a VALID loop in
// double. Known values pin TFLite's conventions themselves (the extra SAME row at the bottom,
// half-pixel bilinear sampling).
//
// Tolerance of a K-term float32 dot product against the exact double value: the float sum's
// error is at most about K·eps·Σ|xᵢwᵢ| (eps = 2⁻²³); we allow (K + 4)·eps·Σ|terms| per element,
// so a wrong tap or index fails by orders of magnitude while honest rounding passes.
#include "model/ref/conv_ref.h"
#include "tests/testutil.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace haptic {
namespace {

using ref::Nhwc;
using tflite::Activation;
using tflite::Padding;

constexpr double kEps = 1.1920929e-7;

size_t idx(Nhwc s, int n, int y, int x, int c) {
  return ((size_t(n) * s.h + y) * s.w + x) * s.c + c;
}

// The output size and padding the TFLite rule implies, written from its definition.
struct Pads {
  int out, before, after;
};
Pads pads_of(int in, int k, int s, Padding p) {
  if (p == Padding::Valid) return {(in - k) / s + 1, 0, 0};
  const int out = int(std::ceil(double(in) / s));
  const int total = std::max(0, (out - 1) * s + k - in);
  return {out, total / 2, total - total / 2};
}

// x copied into a larger tensor filled with `fill`.
std::vector<double> padded(const std::vector<float>& x, Nhwc xs, Pads py, Pads px, double fill,
                           Nhwc* ps) {
  *ps = {xs.n, xs.h + py.before + py.after, xs.w + px.before + px.after, xs.c};
  std::vector<double> p(ps->size(), fill);
  for (int n = 0; n < xs.n; ++n)
    for (int y = 0; y < xs.h; ++y)
      for (int xx = 0; xx < xs.w; ++xx)
        for (int c = 0; c < xs.c; ++c)
          p[idx(*ps, n, y + py.before, xx + px.before, c)] = x[idx(xs, n, y, xx, c)];
  return p;
}

double act_d(double v, Activation a) {
  if (a == Activation::Relu) return std::max(v, 0.0);
  if (a == Activation::Relu6) return std::min(std::max(v, 0.0), 6.0);
  return v;
}

struct Want {
  std::vector<double> v, scale;  // exact value, Σ|terms| per element
};

void expect_close(const std::vector<float>& got, const Want& want, double k_terms,
                  const std::string& what) {
  ASSERT_EQ(got.size(), want.v.size()) << what;
  for (size_t i = 0; i < got.size(); ++i) {
    const double tol = (k_terms + 4) * kEps * want.scale[i] + 1e-30;
    ASSERT_LE(std::abs(got[i] - want.v[i]), tol)
        << what << ": element " << i << " got " << got[i] << " want " << want.v[i];
  }
}

struct ConvCase {
  int n, h, w, i, o, k, s;
  Padding p;
  Activation act;
  bool depthwise, bias;
};

std::string name(const ConvCase& c) {
  return std::string(c.depthwise ? "dw" : "conv") + " " + std::to_string(c.n) + "x" +
         std::to_string(c.h) + "x" + std::to_string(c.w) + "x" + std::to_string(c.i) + "->" +
         std::to_string(c.o) + " k" + std::to_string(c.k) + " s" + std::to_string(c.s) +
         (c.p == Padding::Same ? " SAME" : " VALID") + " act" + std::to_string(int(c.act)) +
         (c.bias ? " bias" : "");
}

void run_conv_case(const ConvCase& c, uint64_t seed) {
  SCOPED_TRACE(name(c) + " seed " + std::to_string(seed));
  const Pads py = pads_of(c.h, c.k, c.s, c.p), px = pads_of(c.w, c.k, c.s, c.p);
  const int O = c.depthwise ? c.i : c.o;
  const Nhwc xs{c.n, c.h, c.w, c.i}, ys{c.n, py.out, px.out, O};
  auto x = test::random_floats(xs.size(), seed);
  const size_t wn = c.depthwise ? size_t(c.k) * c.k * c.i : size_t(O) * c.k * c.k * c.i;
  auto w = test::random_floats(wn, seed + 1);
  auto b = test::random_floats(O, seed + 2);
  // Scale up so RELU6 clips some values.
  for (auto& v : x) v *= 3.f;

  Nhwc ps;
  const auto xp = padded(x, xs, py, px, 0.0, &ps);
  Want want{std::vector<double>(ys.size()), std::vector<double>(ys.size())};
  for (int n = 0; n < ys.n; ++n)
    for (int oy = 0; oy < ys.h; ++oy)
      for (int ox = 0; ox < ys.w; ++ox)
        for (int o = 0; o < O; ++o) {
          double s = c.bias ? b[o] : 0.0, a = c.bias ? std::abs(b[o]) : 0.0;
          for (int ky = 0; ky < c.k; ++ky)
            for (int kx = 0; kx < c.k; ++kx) {
              const int yy = oy * c.s + ky, xx = ox * c.s + kx;
              if (c.depthwise) {
                const double t = xp[idx(ps, n, yy, xx, o)] * w[(size_t(ky) * c.k + kx) * c.i + o];
                s += t, a += std::abs(t);
              } else {
                for (int i = 0; i < c.i; ++i) {
                  const double t = xp[idx(ps, n, yy, xx, i)] *
                                   w[((size_t(o) * c.k + ky) * c.k + kx) * c.i + i];
                  s += t, a += std::abs(t);
                }
              }
            }
          want.v[idx(ys, n, oy, ox, o)] = act_d(s, c.act);
          want.scale[idx(ys, n, oy, ox, o)] = a;
        }
  std::vector<float> y(ys.size(), 1234.f);
  ref::Window win{c.k, c.k, c.s, c.s, c.p, c.act};
  if (c.depthwise)
    ref::depthwise_conv2d(x.data(), xs, w.data(), c.bias ? b.data() : nullptr, y.data(), ys, win);
  else
    ref::conv2d(x.data(), xs, w.data(), c.bias ? b.data() : nullptr, y.data(), ys, win);
  const int terms = c.k * c.k * (c.depthwise ? 1 : c.i) + 1;
  expect_close(y, want, terms, name(c));
}

TEST(ConvRef, AxisPaddingRule) {
  // 5x5 stride 2 SAME: 1 before and 2 after on an even input, 2 and 2 on an odd one.
  EXPECT_EQ(ref::tflite_axis(192, 5, 2, Padding::Same).out, 96);
  EXPECT_EQ(ref::tflite_axis(192, 5, 2, Padding::Same).before, 1);
  EXPECT_EQ(ref::tflite_axis(7, 5, 2, Padding::Same).out, 4);
  EXPECT_EQ(ref::tflite_axis(7, 5, 2, Padding::Same).before, 2);
  // 3x3 stride 2 SAME on an even input: 0 before, 1 after.
  EXPECT_EQ(ref::tflite_axis(224, 3, 2, Padding::Same).out, 112);
  EXPECT_EQ(ref::tflite_axis(224, 3, 2, Padding::Same).before, 0);
  EXPECT_EQ(ref::tflite_axis(5, 3, 1, Padding::Same).before, 1);
  EXPECT_EQ(ref::tflite_axis(6, 2, 2, Padding::Same).before, 0);
  EXPECT_EQ(ref::tflite_axis(7, 2, 2, Padding::Valid).out, 3);
  EXPECT_EQ(ref::tflite_axis(7, 3, 2, Padding::Valid).out, 3);
  for (int in = 1; in < 20; ++in)
    for (int k = 1; k <= 5; ++k)
      for (int s = 1; s <= 2; ++s) {
        const Pads p = pads_of(in, k, s, Padding::Same);
        const auto a = ref::tflite_axis(in, k, s, Padding::Same);
        EXPECT_EQ(a.out, p.out) << in << " " << k << " " << s;
        EXPECT_EQ(a.before, p.before) << in << " " << k << " " << s;
      }
}

TEST(ConvRef, ConvKnownValues) {
  // A 1-channel 4x4 ramp, 3x3 all-ones filter, stride 2 SAME: out 2x2, padding 0 before and
  // 1 after, so output (0,0) sums rows 0..2 / cols 0..2 and output (1,1) rows 2..3 / cols 2..3.
  std::vector<float> x(16);
  for (int i = 0; i < 16; ++i) x[i] = float(i);
  std::vector<float> w(9, 1.f), y(4);
  ref::conv2d(x.data(), {1, 4, 4, 1}, w.data(), nullptr, y.data(), {1, 2, 2, 1},
              {3, 3, 2, 2, Padding::Same, Activation::None});
  EXPECT_EQ(y[0], 0 + 1 + 2 + 4 + 5 + 6 + 8 + 9 + 10);
  EXPECT_EQ(y[1], 2 + 3 + 6 + 7 + 10 + 11);
  EXPECT_EQ(y[2], 8 + 9 + 10 + 12 + 13 + 14);
  EXPECT_EQ(y[3], 10 + 11 + 14 + 15);
  // The same with a bias of −57 and RELU6: sums 45, 39, 66, 50 give −12, −18, 9, −7, so
  // three clip to 0 and one to 6.
  std::vector<float> b{-57.f};
  ref::conv2d(x.data(), {1, 4, 4, 1}, w.data(), b.data(), y.data(), {1, 2, 2, 1},
              {3, 3, 2, 2, Padding::Same, Activation::Relu6});
  EXPECT_EQ(y[0], 0.f);   // 45 − 57
  EXPECT_EQ(y[1], 0.f);   // 39 − 57
  EXPECT_EQ(y[2], 6.f);   // 66 − 57 = 9, clipped
  EXPECT_EQ(y[3], 0.f);   // 50 − 57
}

TEST(ConvRef, FiveByFiveStrideTwoPadsOneBeforeTwoAfter) {
  // A delta filter at tap (0,0) reads the input at (2·o − 1): output 0 reads padding (zero),
  // output 1 reads input row/col 1. A delta at tap (4,4) reads 2·o + 3: the last output (3 of
  // an 8-wide input) reads index 9, the second padded row after.
  const Nhwc xs{1, 8, 8, 1}, ys{1, 4, 4, 1};
  std::vector<float> x(64);
  for (int i = 0; i < 64; ++i) x[i] = float(i + 1);
  std::vector<float> w(25, 0.f), y(16);
  w[0] = 1.f;
  ref::conv2d(x.data(), xs, w.data(), nullptr, y.data(), ys, {5, 5, 2, 2, Padding::Same});
  EXPECT_EQ(y[0], 0.f);
  EXPECT_EQ(y[1 * 4 + 1], x[1 * 8 + 1]);
  EXPECT_EQ(y[3 * 4 + 3], x[5 * 8 + 5]);
  std::fill(w.begin(), w.end(), 0.f);
  w[24] = 1.f;
  ref::depthwise_conv2d(x.data(), xs, w.data(), nullptr, y.data(), ys, {5, 5, 2, 2, Padding::Same});
  EXPECT_EQ(y[0], x[3 * 8 + 3]);
  EXPECT_EQ(y[2 * 4 + 2], x[7 * 8 + 7]);
  EXPECT_EQ(y[3 * 4 + 3], 0.f);  // reads (9, 9): padding
  EXPECT_EQ(y[2 * 4 + 3], 0.f);
}

TEST(ConvRef, ConvAgainstExplicitPadding) {
  uint64_t seed = 1;
  for (Padding p : {Padding::Same, Padding::Valid})
    for (int k : {1, 3, 5})
      for (int s : {1, 2})
        for (auto [h, w] : {std::pair{7, 5}, std::pair{8, 6}, std::pair{6, 9}})
          for (int variant = 0; variant < 2; ++variant)
            run_conv_case({variant ? 2 : 1, h, w, 3, variant ? 5 : 4, k, s, p,
                           variant ? Activation::Relu6 : Activation::None, false, variant == 1},
                          seed += 10);
}

TEST(ConvRef, DepthwiseAgainstExplicitPadding) {
  uint64_t seed = 1000;
  for (Padding p : {Padding::Same, Padding::Valid})
    for (int k : {3, 5})
      for (int s : {1, 2})
        for (auto [h, w] : {std::pair{7, 5}, std::pair{8, 6}, std::pair{5, 10}})
          for (int variant = 0; variant < 2; ++variant)
            run_conv_case({variant ? 2 : 1, h, w, variant ? 3 : 9, 0, k, s, p,
                           variant ? Activation::Relu6 : Activation::None, true, variant == 0},
                          seed += 10);
}

TEST(ConvRef, MaxPoolAgainstExplicitPadding) {
  uint64_t seed = 2000;
  for (Padding p : {Padding::Same, Padding::Valid})
    for (auto [h, w] : {std::pair{7, 5}, std::pair{8, 6}})
      for (int k : {2, 3}) {
        const int s = 2;
        SCOPED_TRACE("h " + std::to_string(h) + " w " + std::to_string(w) + " k " +
                     std::to_string(k));
        const Pads py = pads_of(h, k, s, p), px = pads_of(w, k, s, p);
        const Nhwc xs{2, h, w, 3}, ys{2, py.out, px.out, 3};
        // All negative, so a padded tap read as zero would win and fail the test.
        auto x = test::random_floats(xs.size(), seed++, -2.f, -1.f);
        Nhwc ps;
        const auto xp = padded(x, xs, py, px, -std::numeric_limits<double>::infinity(), &ps);
        std::vector<float> y(ys.size());
        ref::max_pool2d(x.data(), xs, y.data(), ys, {k, k, s, s, p, Activation::None});
        for (int n = 0; n < ys.n; ++n)
          for (int oy = 0; oy < ys.h; ++oy)
            for (int ox = 0; ox < ys.w; ++ox)
              for (int c = 0; c < 3; ++c) {
                double m = -INFINITY;
                for (int ky = 0; ky < k; ++ky)
                  for (int kx = 0; kx < k; ++kx)
                    m = std::max(m, xp[idx(ps, n, oy * s + ky, ox * s + kx, c)]);
                ASSERT_EQ(y[idx(ys, n, oy, ox, c)], float(m)) << n << " " << oy << " " << ox;
              }
      }
}

TEST(ConvRef, PreluAddLogistic) {
  const int pixels = 7, c = 5;
  auto x = test::random_floats(size_t(pixels) * c, 3000);
  auto b = test::random_floats(size_t(pixels) * c, 3001);
  auto alpha = test::random_floats(c, 3002);
  std::vector<float> y(x.size());
  ref::prelu(x.data(), alpha.data(), y.data(), pixels, c);
  for (int p = 0; p < pixels; ++p)
    for (int k = 0; k < c; ++k) {
      const float v = x[p * c + k];
      EXPECT_EQ(y[p * c + k], v < 0 ? alpha[k] * v : v);
    }
  for (Activation a : {Activation::None, Activation::Relu, Activation::Relu6}) {
    std::vector<float> big(x.size());
    for (size_t i = 0; i < x.size(); ++i) big[i] = 5.f * x[i];
    ref::add(big.data(), b.data(), y.data(), x.size(), a);
    for (size_t i = 0; i < x.size(); ++i)
      EXPECT_EQ(y[i], float(act_d(double(big[i] + b[i]), a)));
  }
  ref::logistic(x.data(), y.data(), x.size());
  for (size_t i = 0; i < x.size(); ++i)
    EXPECT_NEAR(y[i], 1.0 / (1.0 + std::exp(-double(x[i]))), 2 * kEps);
  float z = 0.f, out;
  ref::logistic(&z, &out, 1);
  EXPECT_EQ(out, 0.5f);
}

TEST(ConvRef, PadChannelsAndSpace) {
  const Nhwc xs{1, 3, 2, 4}, ys{1, 4, 5, 10};
  auto x = test::random_floats(xs.size(), 4000);
  const int pads[4][2] = {{0, 0}, {1, 0}, {2, 1}, {0, 6}};
  std::vector<float> y(ys.size(), 99.f);
  ref::pad(x.data(), xs, y.data(), ys, pads);
  for (int h = 0; h < ys.h; ++h)
    for (int w = 0; w < ys.w; ++w)
      for (int c = 0; c < ys.c; ++c) {
        const int sh = h - 1, sw = w - 2;
        const bool inside = sh >= 0 && sh < xs.h && sw >= 0 && sw < xs.w && c < xs.c;
        EXPECT_EQ(y[idx(ys, 0, h, w, c)], inside ? x[idx(xs, 0, sh, sw, c)] : 0.f);
      }
}

TEST(ConvRef, ResizeBilinearHalfPixelKnownValues) {
  // 1x2 -> 1x4 (width only), half-pixel centres: source x = (o + 0.5)/2 − 0.5 =
  // −0.25, 0.25, 0.75, 1.25: [a, 0.75a + 0.25b, 0.25a + 0.75b, b] (the ends clamp).
  const float a = 2.f, b = 10.f;
  std::vector<float> x{a, b}, y(4);
  ref::resize_bilinear(x.data(), {1, 1, 2, 1}, y.data(), {1, 1, 4, 1}, false, true);
  EXPECT_FLOAT_EQ(y[0], a);
  EXPECT_FLOAT_EQ(y[1], 0.75f * a + 0.25f * b);
  EXPECT_FLOAT_EQ(y[2], 0.25f * a + 0.75f * b);
  EXPECT_FLOAT_EQ(y[3], b);
  // Legacy (neither option): source x = o/2 = 0, 0.5, 1, 1.5 -> [a, (a+b)/2, b, b].
  ref::resize_bilinear(x.data(), {1, 1, 2, 1}, y.data(), {1, 1, 4, 1}, false, false);
  EXPECT_FLOAT_EQ(y[0], a);
  EXPECT_FLOAT_EQ(y[1], 0.5f * (a + b));
  EXPECT_FLOAT_EQ(y[2], b);
  EXPECT_FLOAT_EQ(y[3], b);
  // align_corners: source x = o·(1/3) -> a + (b − a)·o/3.
  ref::resize_bilinear(x.data(), {1, 1, 2, 1}, y.data(), {1, 1, 4, 1}, true, false);
  for (int o = 0; o < 4; ++o) EXPECT_NEAR(y[o], a + (b - a) * o / 3.0, 1e-5);
}

TEST(ConvRef, ResizeBilinearHalfPixelAgainstFormula) {
  // 6x6 -> 12x12 as in the palm FPN and an odd 5x3 -> 9x7, against bilinear interpolation of
  // the input at source = (o + 0.5)·in/out − 0.5, clamped into [0, in − 1], in double.
  for (auto [ih, iw, oh, ow] : {std::tuple{6, 6, 12, 12}, std::tuple{5, 3, 9, 7}}) {
    const Nhwc xs{2, ih, iw, 3}, ys{2, oh, ow, 3};
    auto x = test::random_floats(xs.size(), 5000 + ih);
    std::vector<float> y(ys.size());
    ref::resize_bilinear(x.data(), xs, y.data(), ys, false, true);
    for (int n = 0; n < 2; ++n)
      for (int oy = 0; oy < oh; ++oy)
        for (int ox = 0; ox < ow; ++ox)
          for (int c = 0; c < 3; ++c) {
            const double sy = std::clamp((oy + 0.5) * ih / oh - 0.5, 0.0, ih - 1.0);
            const double sx = std::clamp((ox + 0.5) * iw / ow - 0.5, 0.0, iw - 1.0);
            const int y0 = int(std::floor(sy)), x0 = int(std::floor(sx));
            const int y1 = std::min(y0 + 1, ih - 1), x1 = std::min(x0 + 1, iw - 1);
            const double fy = sy - y0, fx = sx - x0;
            const double v = (1 - fy) * ((1 - fx) * x[idx(xs, n, y0, x0, c)] +
                                         fx * x[idx(xs, n, y0, x1, c)]) +
                             fy * ((1 - fx) * x[idx(xs, n, y1, x0, c)] +
                                   fx * x[idx(xs, n, y1, x1, c)]);
            // Four float products of values ≤ 1 with weights in [0, 1], plus float rounding of
            // the source coordinate (relative 2 eps on values ≤ 12, times a slope ≤ 2).
            EXPECT_NEAR(y[idx(ys, n, oy, ox, c)], v, 16 * kEps * 12) << oy << " " << ox;
          }
  }
}

TEST(ConvRef, MeanFullyConnectedConcat) {
  const Nhwc xs{2, 7, 7, 5};
  auto x = test::random_floats(xs.size(), 6000);
  std::vector<float> m(2 * 5);
  ref::mean_hw(x.data(), xs, m.data());
  for (int n = 0; n < 2; ++n)
    for (int c = 0; c < 5; ++c) {
      double s = 0;
      for (int p = 0; p < 49; ++p) s += x[(size_t(n) * 49 + p) * 5 + c];
      EXPECT_NEAR(m[n * 5 + c], s / 49, 53 * kEps);  // 49 terms of |x| ≤ 1, then /49
    }
  const int rows = 3, in = 11, out = 4;
  auto fx = test::random_floats(size_t(rows) * in, 6001);
  auto fw = test::random_floats(size_t(out) * in, 6002);
  auto fb = test::random_floats(out, 6003);
  for (Activation a : {Activation::None, Activation::Relu}) {
    std::vector<float> y(size_t(rows) * out);
    ref::fully_connected(fx.data(), rows, in, fw.data(), fb.data(), y.data(), out, a);
    for (int r = 0; r < rows; ++r)
      for (int o = 0; o < out; ++o) {
        double s = fb[o];
        for (int i = 0; i < in; ++i) s += double(fx[r * in + i]) * fw[o * in + i];
        EXPECT_NEAR(y[r * out + o], act_d(s, a), (in + 5) * kEps * (in + 1));
      }
  }
  // Two heads (2 and 3 values per row) joined row by row, as the palm RESHAPE/CONCAT does.
  std::vector<float> h1{1, 2, 3, 4}, h2{5, 6, 7, 8, 9, 10}, y(10);
  const float* parts[] = {h1.data(), h2.data()};
  const size_t inner[] = {2, 3};
  ref::concat(parts, inner, 2, 2, y.data());
  EXPECT_EQ(y, (std::vector<float>{1, 2, 5, 6, 7, 3, 4, 8, 9, 10}));
}

TEST(ConvRef, WrongShapesRefused) {
  std::vector<float> x(64), w(25), y(64);
  EXPECT_THROW(ref::conv2d(x.data(), {1, 8, 8, 1}, w.data(), nullptr, y.data(), {1, 5, 4, 1},
                           {5, 5, 2, 2, Padding::Same}),
               std::invalid_argument);
  const int pads[4][2] = {{0, 0}, {0, 0}, {0, 0}, {0, 1}};
  EXPECT_THROW(ref::pad(x.data(), {1, 2, 2, 1}, y.data(), {1, 2, 2, 3}, pads),
               std::invalid_argument);
}

}  // namespace
}  // namespace haptic
