// The CPU path's bf16 product (model/ref/gemm_bf16.h): its rounding, both ways of computing it
// (oneDNN's bf16 matmul on packed weights, and the emulation on the float32 GEMM) against a
// double-precision product of the same bf16 numbers, and which way a machine takes. The
// emulation runs on every machine; oneDNN where it has a bf16 matmul (AVX-512, with or without
// bf16 units: oneDNN 2.6 has none below AVX-512, e.g. on the AVX2 EPYCs).
#include "model/ref/bf16.h"
#include "model/ref/bf16_probe.h"
#include "model/ref/gemm_bf16.h"
#include "testutil.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

namespace haptic {
namespace {

using ref::Bf16Gemm;
using ref::round_bf16;
constexpr double kEps = 1.1920929e-7;  // float32's unit roundoff is half of it

TEST(Bf16, RoundsToNearestTiesToEven) {
  EXPECT_EQ(round_bf16(1.f), 1.f);
  // bf16 keeps 7 fraction bits: 1 + 2^-7 is the next value after 1.
  const float ulp = std::ldexp(1.f, -7);
  EXPECT_EQ(round_bf16(1.f + ulp / 2), 1.f);                      // tie, to the even 1
  EXPECT_EQ(round_bf16(1.f + 3 * ulp / 2), 1.f + 2 * ulp);        // tie, to the even 1 + 2^-6
  EXPECT_EQ(round_bf16(std::nextafter(1.f + ulp / 2, 2.f)), 1.f + ulp);  // past the tie: up
  EXPECT_EQ(round_bf16(-1.f - ulp / 4), -1.f);
  EXPECT_EQ(round_bf16(std::numeric_limits<float>::max()), INFINITY);  // beyond bf16's largest
  EXPECT_EQ(round_bf16(INFINITY), INFINITY);
  EXPECT_TRUE(std::isnan(round_bf16(NAN)));
  // A NaN whose payload sits in the dropped half only must not become infinity.
  EXPECT_TRUE(std::isnan(ref::bf16_to_float(ref::bf16_bits(std::bit_cast<float>(0x7f800001u)))));
}

TEST(Bf16, WayPerMachine) {
  EXPECT_EQ(ref::choose_bf16_gemm(nullptr, ref::CpuBf16::None, true), Bf16Gemm::Emulated);
  EXPECT_EQ(ref::choose_bf16_gemm(nullptr, ref::CpuBf16::Avx512Bf16, true), Bf16Gemm::OneDnn);
  EXPECT_EQ(ref::choose_bf16_gemm(nullptr, ref::CpuBf16::Avx512Bf16, false), Bf16Gemm::Emulated);
  EXPECT_EQ(ref::choose_bf16_gemm("auto", ref::CpuBf16::AmxBf16, true), Bf16Gemm::OneDnn);
  EXPECT_EQ(ref::choose_bf16_gemm("emulated", ref::CpuBf16::AmxBf16, true), Bf16Gemm::Emulated);
  EXPECT_EQ(ref::choose_bf16_gemm("onednn", ref::CpuBf16::None, true), Bf16Gemm::OneDnn);
  EXPECT_NE(test::error_of([] { ref::choose_bf16_gemm("onednn", ref::CpuBf16::None, false); }).find("use emulated"),
            std::string::npos);
  EXPECT_NE(test::error_of([] { ref::choose_bf16_gemm("amx", ref::CpuBf16::None, true); }).find("HAPTIC_BF16_GEMM"),
            std::string::npos);
  std::printf("  this CPU's bf16 units: %s; oneDNN bf16 matmul: %s; way: %s\n",
              ref::bf16_unit_name(ref::cpu_native_bf16()).c_str(), ref::onednn_bf16_supported() ? "yes" : "no",
              ref::bf16_gemm_name(ref::bf16_gemm()));
}

struct Case {
  int M, N, K, pad, hint;  // pad: extra elements per row of X and Y; hint: the packing's rows
  float beta;
};

TEST(Bf16, BothWaysMatchDoubleOfTheBf16Inputs) {
  // The packed layout's own row count and others (odd, decoder-like, larger), K tails that do
  // not fill oneDNN's pairs (odd K), strided X and Y, and beta (the residual seeded in Y).
  const std::vector<Case> cases = {{1, 1, 1, 0, 1, 0.f},       {7, 33, 19, 3, 7, 0.f},
                                   {8, 130, 64, 0, 8, 1.f},    {37, 300, 70, 5, 8, 1.f},
                                   {130, 45, 513, 1, 256, 0.f}, {257, 129, 96, 0, 257, 0.5f}};
  for (const Case& c : cases) {
    const int ldx = c.K + c.pad, ldy = c.N + c.pad;
    const auto x = test::random_floats(size_t(c.M) * ldx, 1), w = test::random_floats(size_t(c.N) * c.K, 2),
               y0 = test::random_floats(size_t(c.M) * ldy, 3);
    std::vector<double> exact(size_t(c.M) * c.N), mag(exact.size()), exact_f32(exact.size());
    for (int m = 0; m < c.M; ++m)
      for (int n = 0; n < c.N; ++n) {
        double s = double(c.beta) * y0[size_t(m) * ldy + n], a = std::abs(s), f = s;
        for (int k = 0; k < c.K; ++k) {
          const float xv = x[size_t(m) * ldx + k], wv = w[size_t(n) * c.K + k];
          const double p = double(round_bf16(xv)) * round_bf16(wv);
          s += p;
          a += std::abs(p);
          f += double(xv) * wv;
        }
        exact[size_t(m) * c.N + n] = s;
        mag[size_t(m) * c.N + n] = a;
        exact_f32[size_t(m) * c.N + n] = f;
      }
    for (Bf16Gemm way : {Bf16Gemm::OneDnn, Bf16Gemm::Emulated}) {
      if (way == Bf16Gemm::OneDnn && !ref::onednn_bf16_supported()) continue;  // printed above
      SCOPED_TRACE(std::string(ref::bf16_gemm_name(way)) + " " + std::to_string(c.M) + "x" +
                   std::to_string(c.N) + "x" + std::to_string(c.K));
      const ref::Bf16Weight wb(w.data(), c.N, c.K, c.hint, way);
      std::vector<float> y = y0;
      wb.gemm(x.data(), ldx, y.data(), ldy, c.M, c.beta);
      // The products of bf16 numbers are exact in float32 (8-bit significands), so only the
      // float32 sums round: any order of K + 1 additions and the store is within
      // (K + 2)·u·Σ|terms| (u = eps/2), taken as (K + 2)·eps for margin.
      double worst = 0, off_f32 = 0, scale = 0;
      for (int m = 0; m < c.M; ++m)
        for (int n = 0; n < c.N; ++n) {
          const size_t i = size_t(m) * c.N + n;
          const double got = y[size_t(m) * ldy + n];
          worst = std::max(worst, std::abs(got - exact[i]) / ((c.K + 2) * kEps * mag[i] + 1e-30));
          off_f32 = std::max(off_f32, std::abs(got - exact_f32[i]));
          scale = std::max(scale, std::abs(exact_f32[i]));
        }
      EXPECT_LE(worst, 1.0) << "error over the float32 summation bound";
      // Really bf16: 2^-9 relative on each operand moves a K-term sum of [-1, 1] numbers by
      // ~1e-3 of its size, a float32 product by ~1e-7; 1e-4 separates them.
      if (c.K >= 16) EXPECT_GT(off_f32, 1e-4 * scale) << "the product looks float32, not bf16";
      // Padding past each row's K or N untouched.
      for (int m = 0; m < c.M; ++m)
        for (int n = c.N; n < ldy; ++n) EXPECT_EQ(y[size_t(m) * ldy + n], y0[size_t(m) * ldy + n]);
    }
  }
}

TEST(Bf16, SpeedupAtTheReleasedMlpShape) {
  // ViT-H's fc1 (1280 -> 5120) at the GEMM table's 512 rows; printed for the note, not a bar
  // (the speed depends on the machine: emulated bf16 runs at float32's).
  const double s = ref::measure_bf16_speedup(512, 5120, 1280);
  std::printf("  bf16 %s / f32 speed at 512x5120x1280: %.2fx\n", ref::bf16_gemm_name(ref::bf16_gemm()), s);
  EXPECT_GT(s, 0.0);
}

}  // namespace
}  // namespace haptic
