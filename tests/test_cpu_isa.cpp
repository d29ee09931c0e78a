// The CPU path's instruction-set dispatch (model/ref/cpu_isa.h): the choice rule, and every
// level this CPU runs giving the same results within float32 rounding, each checked against
// double-precision sums (so a level that is wrong fails, not just one that differs from
// another). The AVX-512 units are compiled on every x86-64 build; here they run only where the
// CPU has AVX-512, and are never chosen where it does not.
//
// Tolerances: a float32 sum of K products differs from the exact one by at most about
// K·eps·Σ|xᵢwᵢ| (any order, FMA or not); the tests allow twice that with eps = 2^-23 and, for
// the transcendental functions, Eigen's few-ulp erf / exp: GELU's 0.5·x·(1 + erf) inherits
// erf's absolute error times |x| (large where 1 + erf cancels), plus 1e-7 absolute near zero.
#include "model/detector/isa/detector_kernels.h"
#include "model/ref/cpu_isa.h"
#include "model/ref/isa/ref_kernels.h"
#include "tests/testutil.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <vector>

namespace haptic {
namespace {

using ref::CpuIsa;
constexpr double kEps = 1.1920929e-7;

std::vector<CpuIsa> runnable() {
  std::vector<CpuIsa> v;
  for (CpuIsa i : ref::built_isas())
    if (ref::cpu_supports(i)) v.push_back(i);
  return v;
}

TEST(CpuIsa, ChoiceRule) {
  EXPECT_EQ(ref::choose_isa(nullptr, CpuIsa::Avx2), CpuIsa::Avx2);
  EXPECT_EQ(ref::choose_isa("baseline", CpuIsa::Avx2), CpuIsa::Baseline);
  EXPECT_EQ(ref::choose_isa("baseline", CpuIsa::Baseline), CpuIsa::Baseline);
  const std::string bad = test::error_of([] { ref::choose_isa("sse9", CpuIsa::Avx2); });
  EXPECT_NE(bad.find("HAPTIC_CPU_ISA='sse9'"), std::string::npos) << bad;
  EXPECT_NE(bad.find("baseline"), std::string::npos) << bad;
#if HAPTIC_ISA_X86
  EXPECT_EQ(ref::choose_isa("AVX2", CpuIsa::Avx512), CpuIsa::Avx2);
  EXPECT_EQ(ref::choose_isa(nullptr, CpuIsa::Avx512), CpuIsa::Avx512);
  // A level above the CPU's is refused, never run.
  const std::string above = test::error_of([] { ref::choose_isa("avx512", CpuIsa::Avx2); });
  EXPECT_NE(above.find("at most avx2"), std::string::npos) << above;
#endif
}

TEST(CpuIsa, BestSupportedIsChosen) {
  const std::vector<CpuIsa> r = runnable();
  ASSERT_FALSE(r.empty());
  EXPECT_EQ(r.front(), CpuIsa::Baseline);
  EXPECT_EQ(ref::best_supported_isa(), r.back());
  EXPECT_TRUE(ref::cpu_supports(ref::best_supported_isa()));
  EXPECT_EQ(ref::cpu_isa(), ref::choose_isa(std::getenv("HAPTIC_CPU_ISA"), ref::best_supported_isa()));
  // The tables in use are the chosen level's.
  EXPECT_EQ(ref::ref_kernels().isa, ref::cpu_isa());
  EXPECT_EQ(detector::detector_kernels().isa, ref::cpu_isa());
#if HAPTIC_ISA_X86
  EXPECT_EQ(ref::built_isas().size(), 3u);  // the AVX-512 units are built on every x86-64 build
  EXPECT_EQ(ref::ref_kernels(CpuIsa::Avx512).isa, CpuIsa::Avx512);
  EXPECT_EQ(detector::detector_kernels(CpuIsa::Avx512).panel, 32);
  EXPECT_EQ(detector::detector_kernels(CpuIsa::Avx2).panel, 16);
#endif
  EXPECT_EQ(detector::detector_kernels(CpuIsa::Baseline).panel, 8);
  std::printf("this CPU runs: best %s, in use %s\n", ref::isa_name(ref::best_supported_isa()).c_str(),
              ref::isa_name(ref::cpu_isa()).c_str());
}

// y = x·wᵀ (M,N,K) in double, and Σ|x||w| for the bound.
void gemm_exact(const std::vector<float>& x, const std::vector<float>& w, int M, int N, int K,
                std::vector<double>& y, std::vector<double>& mag) {
  y.assign(size_t(M) * N, 0.0);
  mag.assign(size_t(M) * N, 0.0);
  for (int m = 0; m < M; ++m)
    for (int n = 0; n < N; ++n)
      for (int k = 0; k < K; ++k) {
        const double p = double(x[size_t(m) * K + k]) * w[size_t(n) * K + k];
        y[size_t(m) * N + n] += p;
        mag[size_t(m) * N + n] += std::abs(p);
      }
}

double gelu_exact(double v) { return 0.5 * v * (1.0 + std::erf(v / std::sqrt(2.0))); }

TEST(CpuIsa, RefKernelsOnEveryLevel) {
  const int M = 37, N = 45, K = 70;  // no size a multiple of any packet
  const auto x = test::random_floats(size_t(M) * K, 1), w = test::random_floats(size_t(N) * K, 2);
  const auto b = test::random_floats(N, 3), r = test::random_floats(size_t(M) * N, 4);
  std::vector<double> exact, mag;
  gemm_exact(x, w, M, N, K, exact, mag);
  for (CpuIsa isa : runnable()) {
    SCOPED_TRACE(ref::isa_name(isa));
    const ref::RefKernels& k = ref::ref_kernels(isa);
    ASSERT_EQ(k.isa, isa);
    // GEMM, then bias + GELU + residual on it.
    std::vector<float> y(size_t(M) * N);
    k.gemm_nt(x.data(), K, w.data(), K, y.data(), N, M, N, K, 0.f);
    for (size_t i = 0; i < y.size(); ++i)
      ASSERT_NEAR(y[i], exact[i], 2 * K * kEps * mag[i] + 1e-30) << i;
    std::vector<float> g = y;
    k.bias_act_residual(g.data(), b.data(), M, N, ref::Act::Gelu, r.data());
    for (size_t i = 0; i < g.size(); ++i) {
      const double in = double(y[i]) + b[i % N], want = gelu_exact(in) + r[i];
      // erf to 4 ulp of a value below 1 (≤ 2·eps) costs 0.5·|x|·2·eps, allowed 4x;
      // the rest is a few roundings of the result and the residual.
      ASSERT_NEAR(g[i], want, 8 * kEps * (std::abs(want) + 2 * std::abs(r[i])) + 4 * kEps * std::abs(in) + 1e-7) << i;
    }
    // LayerNorm: mean and variance in double, so within a few float roundings of exact.
    const auto gamma = test::random_floats(K, 5), beta = test::random_floats(K, 6);
    std::vector<float> ln(size_t(M) * K);
    k.layernorm(x.data(), gamma.data(), beta.data(), ln.data(), M, K, 1e-6f);
    for (int m = 0; m < M; ++m) {
      double mean = 0, var = 0;
      for (int c = 0; c < K; ++c) mean += x[size_t(m) * K + c];
      mean /= K;
      for (int c = 0; c < K; ++c) var += std::pow(x[size_t(m) * K + c] - mean, 2);
      const double inv = 1 / std::sqrt(var / K + 1e-6);
      for (int c = 0; c < K; ++c) {
        const double z = (x[size_t(m) * K + c] - mean) * inv;
        ASSERT_NEAR(ln[size_t(m) * K + c], z * gamma[c] + beta[c], 4 * kEps * (std::abs(z) + 1)) << m << "," << c;
      }
    }
    // Attention over 2 sequences x 3 heads of 7 dims: softmax(q·kᵀ·s)·v, rows of length 21.
    const int B = 2, H = 3, dh = 7, Lq = 5, Lk = 9, ld = H * dh;
    const auto q = test::random_floats(size_t(B) * Lq * ld, 7), kk = test::random_floats(size_t(B) * Lk * ld, 8),
               v = test::random_floats(size_t(B) * Lk * ld, 9);
    std::vector<float> o(size_t(B) * Lq * ld);
    const float scale = 0.37f;
    k.attention(q.data(), ld, kk.data(), ld, v.data(), ld, o.data(), ld, B, H, Lq, Lk, dh, scale);
    for (int s = 0; s < B; ++s)
      for (int h = 0; h < H; ++h)
        for (int i = 0; i < Lq; ++i) {
          std::vector<double> p(Lk);
          double mx = -1e300, sum = 0;
          for (int j = 0; j < Lk; ++j) {
            double d = 0;
            for (int c = 0; c < dh; ++c)
              d += double(q[(size_t(s) * Lq + i) * ld + h * dh + c]) * scale * kk[(size_t(s) * Lk + j) * ld + h * dh + c];
            p[j] = d;
            mx = std::max(mx, d);
          }
          for (double& e : p) sum += (e = std::exp(e - mx));
          for (int c = 0; c < dh; ++c) {
            double want = 0;
            for (int j = 0; j < Lk; ++j) want += p[j] / sum * v[(size_t(s) * Lk + j) * ld + h * dh + c];
            // |v| ≤ 1 and the weights sum to 1: each output is within a few dozen roundings.
            ASSERT_NEAR(o[(size_t(s) * Lq + i) * ld + h * dh + c], want, 64 * kEps);
          }
        }
  }
}

// The detector kernels of every level against the plain loops of model/ref/conv_ref.h, on
// channel counts that leave tails at every packet width and on the register-reuse shapes.
TEST(CpuIsa, DetectorKernelsOnEveryLevel) {
  struct Case {
    int h, w, c, o, k, s;
    tflite::Padding p;
  };
  const Case cases[] = {{9, 11, 37, 21, 3, 1, tflite::Padding::Same},
                        {12, 12, 48, 40, 3, 2, tflite::Padding::Same},
                        {10, 13, 32, 17, 5, 1, tflite::Padding::Valid},
                        {11, 9, 64, 8, 5, 2, tflite::Padding::Same}};
  for (const Case& cs : cases) {
    const ref::Window win{cs.k, cs.k, cs.s, cs.s, cs.p, tflite::Activation::None};
    const ref::Nhwc xs{1, cs.h, cs.w, cs.c};
    const auto ay = ref::tflite_axis(cs.h, cs.k, cs.s, cs.p), ax = ref::tflite_axis(cs.w, cs.k, cs.s, cs.p);
    const ref::Nhwc ds{1, ay.out, ax.out, cs.c}, ys{1, ay.out, ax.out, cs.o};
    const auto x = test::random_floats(xs.size(), 10), dw = test::random_floats(size_t(cs.k) * cs.k * cs.c, 11),
               fw = test::random_floats(size_t(cs.o) * cs.k * cs.k * cs.c, 12),
               db = test::random_floats(cs.c, 13), fb = test::random_floats(cs.o, 14);
    // Plain loops, and the same on |x|, |w| for the bound (bias included: |b| adds to Σ).
    auto absv = [](std::vector<float> v) { for (float& e : v) e = std::abs(e); return v; };
    std::vector<float> d_ref(ds.size()), d_mag(ds.size()), f_ref(ys.size()), f_mag(ys.size());
    ref::depthwise_conv2d(x.data(), xs, dw.data(), db.data(), d_ref.data(), ds, win);
    ref::depthwise_conv2d(absv(x).data(), xs, absv(dw).data(), absv(db).data(), d_mag.data(), ds, win);
    ref::conv2d(x.data(), xs, fw.data(), fb.data(), f_ref.data(), ys, win);
    ref::conv2d(absv(x).data(), xs, absv(fw).data(), absv(fb).data(), f_mag.data(), ys, win);
    const double kd = 2.0 * (cs.k * cs.k + 1) * kEps, kf = 2.0 * (cs.k * cs.k * cs.c + 1) * kEps;
    for (CpuIsa isa : runnable()) {
      SCOPED_TRACE(ref::isa_name(isa) + " case c=" + std::to_string(cs.c) + " k=" + std::to_string(cs.k) +
                   " s=" + std::to_string(cs.s));
      const detector::DetectorKernels& k = detector::detector_kernels(isa);
      ASSERT_EQ(k.isa, isa);
      detector::Epilogue e;
      std::vector<float> y(ds.size());
      e.bias = db.data();
      k.depthwise_conv(x.data(), xs, dw.data(), ds, win, y.data(), e);
      for (size_t i = 0; i < y.size(); ++i) ASSERT_NEAR(y[i], d_ref[i], kd * d_mag[i] + 1e-30) << i;
      const detector::PackedWeights pw = detector::pack_weights(fw.data(), cs.o, cs.k * cs.k * cs.c, k.panel);
      std::vector<float> z(ys.size());
      e.bias = fb.data();
      k.conv_epilogue(x.data(), xs, ys, win, pw, z.data(), e);
      for (size_t i = 0; i < z.size(); ++i) ASSERT_NEAR(z[i], f_ref[i], kf * f_mag[i] + 1e-30) << i;
      // Weights packed for another level's panel are refused, not misread.
      const int other = k.panel == 8 ? 16 : 8;
      const detector::PackedWeights wrong = detector::pack_weights(fw.data(), cs.o, cs.k * cs.k * cs.c, other);
      EXPECT_THROW(k.conv_epilogue(x.data(), xs, ys, win, wrong, z.data(), e), std::logic_error);
    }
  }
}

}  // namespace
}  // namespace haptic
