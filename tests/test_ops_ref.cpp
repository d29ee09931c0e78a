// The CPU reference ops against naive double loops: the ground truth for every other test.
// Tolerances follow the float32 error bound of a K-term dot product: about K·eps·Σ|xᵢwᵢ|
// (plus a few output ulps), taken per element, so a wrong index or order fails by orders of
// magnitude while honest rounding passes.
#include "model/io/array.h"
#include "model/ref/ops_ref.h"
#include "tests/testutil.h"

#include <cmath>
#include <cstdint>
#include <vector>

namespace haptic {
namespace {

constexpr double kEps = 1.1920929e-7;  // float32 machine epsilon

using test::random_floats;

double gelu_d(double x) { return 0.5 * x * (1.0 + std::erf(x / std::sqrt(2.0))); }

struct Bound {
  std::vector<double> ref, scale;  // per element: exact value, Σ|terms|
};

// Naive Y = act(X·Wᵀ + b) + R in double, with the per-element magnitude for the bound.
Bound naive_linear(const std::vector<float>& X, const std::vector<float>& W, const float* b,
                   int M, int N, int K, bool gelu, const float* R) {
  Bound o{std::vector<double>(size_t(M) * N), std::vector<double>(size_t(M) * N)};
  for (int m = 0; m < M; ++m)
    for (int n = 0; n < N; ++n) {
      double s = b ? b[n] : 0.0, a = b ? std::abs(b[n]) : 0.0;
      for (int k = 0; k < K; ++k) {
        s += double(X[size_t(m) * K + k]) * W[size_t(n) * K + k];
        a += std::abs(double(X[size_t(m) * K + k]) * W[size_t(n) * K + k]);
      }
      if (gelu) s = gelu_d(s);  // GELU's slope is at most 1.13: the bound carries through
      double r = R ? R[size_t(m) * N + n] : 0.0;
      o.ref[size_t(m) * N + n] = s + r;
      o.scale[size_t(m) * N + n] = 1.2 * a + std::abs(s) + std::abs(r);
    }
  return o;
}

void expect_within(const std::vector<float>& got, const Bound& b, double k_terms,
                   const char* what) {
  ASSERT_EQ(got.size(), b.ref.size()) << what;
  double worst = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    const double tol = (k_terms + 4) * kEps * b.scale[i] + 1e-30;
    const double err = std::abs(double(got[i]) - b.ref[i]);
    ASSERT_LE(err, tol) << what << ": element " << i << " got " << got[i] << " want " << b.ref[i];
    worst = std::max(worst, err / tol);
  }
  ::testing::Test::RecordProperty(what, std::to_string(worst));
}

const int kSizes[] = {1, 7, 33};

TEST(OpsRef, Linear) {
  uint64_t seed = 100;
  for (int M : kSizes)
    for (int N : kSizes)
      for (int K : kSizes)
        for (int variant = 0; variant < 4; ++variant) {
          SCOPED_TRACE("seed " + std::to_string(seed) + " M=" + std::to_string(M) + " N=" +
                       std::to_string(N) + " K=" + std::to_string(K) + " variant " +
                       std::to_string(variant));
          auto X = random_floats(size_t(M) * K, seed++);
          auto W = random_floats(size_t(N) * K, seed++);
          auto b = random_floats(N, seed++);
          auto R = random_floats(size_t(M) * N, seed++);
          const bool gelu = variant & 1, resid = variant & 2;
          const float* bp = variant == 0 ? nullptr : b.data();
          Bound want = naive_linear(X, W, bp, M, N, K, gelu, resid ? R.data() : nullptr);
          std::vector<float> Y(size_t(M) * N, 123.f);
          ref::linear(X.data(), W.data(), bp, Y.data(), M, N, K,
                      gelu ? ref::Act::Gelu : ref::Act::None, resid ? R.data() : nullptr);
          expect_within(Y, want, K, "linear");
          if (resid) {  // Y aliasing R, the residual-stream update
            std::vector<float> Y2 = R;
            ref::linear(X.data(), W.data(), bp, Y2.data(), M, N, K,
                        gelu ? ref::Act::Gelu : ref::Act::None, Y2.data());
            expect_within(Y2, want, K, "linear aliased");
          }
        }
}

TEST(OpsRef, LinearF16Weights) {
  uint64_t seed = 900;
  for (int M : kSizes)
    for (int K : kSizes) {
      const int N = 7;
      SCOPED_TRACE("seed " + std::to_string(seed) + " M=" + std::to_string(M) + " K=" +
                   std::to_string(K));
      auto X = random_floats(size_t(M) * K, seed++);
      auto Wf = random_floats(size_t(N) * K, seed++);
      auto b = random_floats(N, seed++);
      std::vector<uint16_t> Wh(Wf.size());
      std::vector<float> Wr(Wf.size());  // the values the half weights hold exactly
      for (size_t i = 0; i < Wf.size(); ++i) {
        Wh[i] = float_to_half(Wf[i]);
        Wr[i] = half_to_float(Wh[i]);
      }
      Bound want = naive_linear(X, Wr, b.data(), M, N, K, true, nullptr);
      std::vector<float> Y(size_t(M) * N);
      ref::linear_f16w(X.data(), Wh.data(), b.data(), Y.data(), M, N, K, ref::Act::Gelu);
      expect_within(Y, want, K, "linear_f16w");
    }
}

TEST(OpsRef, LayerNorm) {
  uint64_t seed = 200;
  for (int rows : kSizes)
    for (int cols : {1, 7, 33, 1280})
      for (float eps : {1e-6f, 1e-5f}) {
        SCOPED_TRACE("seed " + std::to_string(seed) + " rows=" + std::to_string(rows) +
                     " cols=" + std::to_string(cols));
        // A large common offset makes a one-pass (E[x²] − E[x]²) variance visibly wrong.
        auto X = random_floats(size_t(rows) * cols, seed++, 99.f, 101.f);
        auto g = random_floats(cols, seed++, 0.5f, 1.5f);
        auto be = random_floats(cols, seed++);
        std::vector<float> Y(X.size());
        ref::layernorm(X.data(), g.data(), be.data(), Y.data(), rows, cols, eps);
        for (int r = 0; r < rows; ++r) {
          double mean = 0, var = 0;
          for (int c = 0; c < cols; ++c) mean += X[size_t(r) * cols + c];
          mean /= cols;
          for (int c = 0; c < cols; ++c) {
            double d = X[size_t(r) * cols + c] - mean;
            var += d * d;
          }
          var /= cols;
          for (int c = 0; c < cols; ++c) {
            double n = (X[size_t(r) * cols + c] - mean) / std::sqrt(var + eps);
            double want = n * g[c] + be[c];
            double tol = 8 * kEps * (std::abs(n * g[c]) + std::abs(be[c]) + 1);
            ASSERT_NEAR(Y[size_t(r) * cols + c], want, tol) << "row " << r << " col " << c;
          }
        }
      }
}

TEST(OpsRef, Attention) {
  uint64_t seed = 300;
  struct Case { int batch, heads, Lq, Lk, dh; };
  const Case cases[] = {{1, 1, 1, 1, 1},  {2, 3, 7, 7, 7},    {1, 2, 1, 33, 16},
                        {3, 1, 33, 1, 7}, {2, 4, 7, 33, 33},  {1, 16, 33, 33, 8}};
  for (const Case& c : cases) {
    SCOPED_TRACE("seed " + std::to_string(seed) + " batch=" + std::to_string(c.batch) +
                 " heads=" + std::to_string(c.heads) + " Lq=" + std::to_string(c.Lq) +
                 " Lk=" + std::to_string(c.Lk) + " dh=" + std::to_string(c.dh));
    const int w = c.heads * c.dh;
    // Strided layouts as the network uses them: q, k, v side by side in one qkv buffer.
    const int ldq = 3 * w + 1, ldk = 3 * w + 1, ldv = 3 * w + 1, ldo = w + 2;
    auto qkv_q = random_floats(size_t(c.batch) * c.Lq * ldq, seed++, -3.f, 3.f);
    auto qkv_k = random_floats(size_t(c.batch) * c.Lk * ldk, seed++, -3.f, 3.f);
    const float* Q = qkv_q.data();
    const float* K = qkv_k.data() + w;
    const float* V = qkv_k.data() + 2 * w;
    const float scale = 1.f / std::sqrt(float(c.dh));
    std::vector<float> O(size_t(c.batch) * c.Lq * ldo, 7.f);
    ref::attention(Q, ldq, K, ldk, V, ldv, O.data(), ldo, c.batch, c.heads, c.Lq, c.Lk, c.dh,
                   scale);
    for (int s = 0; s < c.batch; ++s)
      for (int h = 0; h < c.heads; ++h)
        for (int i = 0; i < c.Lq; ++i) {
          std::vector<double> p(c.Lk);
          double mx = -1e300, sum = 0, qk_mag = 0;
          for (int j = 0; j < c.Lk; ++j) {
            double d = 0, a = 0;
            for (int e = 0; e < c.dh; ++e) {
              double prod = double(Q[(size_t(s) * c.Lq + i) * ldq + h * c.dh + e]) *
                            K[(size_t(s) * c.Lk + j) * ldk + h * c.dh + e];
              d += prod;
              a += std::abs(prod);
            }
            p[j] = d * scale;
            qk_mag = std::max(qk_mag, a * scale);
            mx = std::max(mx, p[j]);
          }
          for (int j = 0; j < c.Lk; ++j) sum += (p[j] = std::exp(p[j] - mx));
          for (int e = 0; e < c.dh; ++e) {
            double o = 0, vmax = 0;
            for (int j = 0; j < c.Lk; ++j) {
              double v = V[(size_t(s) * c.Lk + j) * ldv + h * c.dh + e];
              o += p[j] / sum * v;
              vmax = std::max(vmax, std::abs(v));
            }
            // Score error (dh·eps·Σ|qk|) moves each weight by that much relative; plus the
            // Lk-term weighted sum.
            const double tol = ((c.dh + 4) * kEps * qk_mag * 2 + (c.Lk + 8) * kEps) * vmax;
            const float got = O[(size_t(s) * c.Lq + i) * ldo + h * c.dh + e];
            ASSERT_NEAR(got, o, tol) << "seq " << s << " head " << h << " q " << i << " d " << e;
          }
        }
    // Padding columns of O stay untouched.
    for (int r = 0; r < c.batch * c.Lq; ++r)
      for (int e = w; e < ldo; ++e) ASSERT_EQ(O[size_t(r) * ldo + e], 7.f);
  }
}

TEST(OpsRef, StableSoftmaxOnLargeScores) {
  // Scores near 1e4 overflow exp() without the max subtraction.
  const int dh = 2, Lk = 3;
  std::vector<float> Q = {100.f, 100.f};
  std::vector<float> K = {50.f, 50.f, 49.f, 49.f, 0.f, 0.f};
  std::vector<float> V = {1.f, 2.f, 3.f, 4.f, 5.f, 6.f};
  std::vector<float> O(2);
  ref::attention(Q.data(), dh, K.data(), dh, V.data(), dh, O.data(), dh, 1, 1, 1, Lk, dh, 1.f);
  // Weights e^0, e^-200, 0: the first key alone.
  EXPECT_NEAR(O[0], 1.f, 1e-6);
  EXPECT_NEAR(O[1], 2.f, 1e-6);
}

TEST(OpsRef, ElementwiseAndGelu) {
  for (int n : kSizes) {
    auto x = random_floats(size_t(n) * 33, 400 + n, -6.f, 6.f);
    auto y = random_floats(size_t(n) * 33, 500 + n);
    auto v = random_floats(33, 600 + n);
    auto a = x;
    ref::add(a.data(), y.data(), int64_t(a.size()));
    for (size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i], x[i] + y[i]);
    auto r = x;
    ref::add_row(r.data(), v.data(), n, 33);
    for (size_t i = 0; i < r.size(); ++i) ASSERT_EQ(r[i], x[i] + v[i % 33]);
    auto g = x;
    ref::gelu(g.data(), int64_t(g.size()));
    for (size_t i = 0; i < g.size(); ++i)
      ASSERT_NEAR(g[i], gelu_d(x[i]), 4 * kEps * (std::abs(x[i]) + 1e-3)) << "x=" << x[i];
  }
  // The tanh approximation differs from erf GELU by ~1e-4 near |x| = 2: make sure it is erf.
  float t = 2.f;
  ref::gelu(&t, 1);
  EXPECT_NEAR(t, gelu_d(2.0), 1e-6);
}

TEST(OpsRef, PatchEmbed) {
  uint64_t seed = 700;
  struct Case { int N, H, Wfull, col0, Wc, pad, p, C; };
  const Case cases[] = {{1, 16, 24, 4, 12, 2, 4, 7},  {2, 7, 9, 1, 7, 2, 4, 1},
                        {3, 33, 40, 3, 33, 0, 8, 33}, {1, 20, 20, 0, 20, 3, 5, 7}};
  for (const Case& c : cases) {
    SCOPED_TRACE("seed " + std::to_string(seed) + " N=" + std::to_string(c.N) + " H=" +
                 std::to_string(c.H) + " Wc=" + std::to_string(c.Wc) + " pad=" +
                 std::to_string(c.pad) + " p=" + std::to_string(c.p));
    auto img = random_floats(size_t(c.N) * 3 * c.H * c.Wfull, seed++, -2.f, 2.f);
    auto Wt = random_floats(size_t(c.C) * 3 * c.p * c.p, seed++);
    auto bias = random_floats(c.C, seed++);
    const int gh = (c.H + 2 * c.pad - c.p) / c.p + 1, gw = (c.Wc + 2 * c.pad - c.p) / c.p + 1;
    std::vector<float> out(size_t(c.N) * gh * gw * c.C);
    ref::patch_embed(img.data(), c.N, c.H, c.Wfull, c.col0, c.Wc, c.pad, c.p, Wt.data(),
                     bias.data(), c.C, out.data());
    const int Kt = 3 * c.p * c.p;
    for (int n = 0; n < c.N; ++n)
      for (int r = 0; r < gh; ++r)
        for (int q = 0; q < gw; ++q)
          for (int o = 0; o < c.C; ++o) {
            // A plain convolution over the explicitly padded, column-sliced image.
            double s = bias[o], a = std::abs(bias[o]);
            for (int ch = 0; ch < 3; ++ch)
              for (int ky = 0; ky < c.p; ++ky)
                for (int kx = 0; kx < c.p; ++kx) {
                  int yy = r * c.p + ky - c.pad, xx = q * c.p + kx - c.pad;
                  double px = (yy >= 0 && yy < c.H && xx >= 0 && xx < c.Wc)
                                  ? img[((size_t(n) * 3 + ch) * c.H + yy) * c.Wfull + c.col0 + xx]
                                  : 0.0;
                  double w = Wt[((size_t(o) * 3 + ch) * c.p + ky) * c.p + kx];
                  s += px * w;
                  a += std::abs(px * w);
                }
            const float got = out[((size_t(n) * gh + r) * gw + q) * c.C + o];
            ASSERT_NEAR(got, s, (Kt + 4) * kEps * a) << "n " << n << " r " << r << " c " << q
                                                      << " out " << o;
          }
  }
}

TEST(OpsRef, Rot6dToMatrix) {
  auto a = random_floats(6 * 33, 800, -2.f, 2.f);
  // Degenerate inputs: zero vectors take the 1e-12 clamp instead of dividing by zero.
  for (int i = 0; i < 6; ++i) a[i] = 0.f;
  a[6] = 1.f, a[7] = 0.f, a[8] = 0.f, a[9] = 2.f, a[10] = 0.f, a[11] = 0.f;  // v ∥ u
  std::vector<float> R(9 * 33);
  ref::rot6d_to_matrix(a.data(), R.data(), 33);
  for (int i = 0; i < 33; ++i) {
    const float* s = a.data() + 6 * i;
    const float* m = R.data() + 9 * i;
    for (float x : std::vector<float>(m, m + 9)) ASSERT_TRUE(std::isfinite(x)) << "set " << i;
    if (i < 2) {
      if (i == 0) {  // u = v = 0: every column is zero
        for (int k = 0; k < 9; ++k) EXPECT_EQ(m[k], 0.f);
      }
      if (i == 1) {  // b1 = x axis, w = 0 → b2 = b3 = 0
        EXPECT_EQ(m[0], 1.f);
        EXPECT_EQ(m[3], 0.f);
        EXPECT_EQ(m[1], 0.f);
        EXPECT_EQ(m[4], 0.f);
      }
      continue;
    }
    // Gram–Schmidt in double, written independently: columns b1, b2, b3.
    double u[3] = {s[0], s[1], s[2]}, v[3] = {s[3], s[4], s[5]};
    double nu = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    double b1[3], b2[3], b3[3];
    for (int k = 0; k < 3; ++k) b1[k] = u[k] / nu;
    double d = b1[0] * v[0] + b1[1] * v[1] + b1[2] * v[2];
    double w[3];
    for (int k = 0; k < 3; ++k) w[k] = v[k] - d * b1[k];
    double nw = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    for (int k = 0; k < 3; ++k) b2[k] = w[k] / nw;
    b3[0] = b1[1] * b2[2] - b1[2] * b2[1];
    b3[1] = b1[2] * b2[0] - b1[0] * b2[2];
    b3[2] = b1[0] * b2[1] - b1[1] * b2[0];
    for (int r = 0; r < 3; ++r) {
      EXPECT_NEAR(m[3 * r + 0], b1[r], 1e-6) << "set " << i << " row " << r;
      EXPECT_NEAR(m[3 * r + 1], b2[r], 1e-6) << "set " << i << " row " << r;
      EXPECT_NEAR(m[3 * r + 2], b3[r], 1e-6) << "set " << i << " row " << r;
    }
    // The six numbers are the first two columns' direction: R00,R10,R20 ∝ (a0,a1,a2).
    EXPECT_NEAR(m[0] * nu, s[0], 1e-5);
    EXPECT_NEAR(m[3] * nu, s[1], 1e-5);
    EXPECT_NEAR(m[6] * nu, s[2], 1e-5);
  }
}

}  // namespace
}  // namespace haptic
