// The kernel self-check (model/ops/kernel_self_check.h) on whatever device runs the tests: every
// family passes as the device comes, and a forced mismatch (a variant's result corrupted, as
// HAPTIC_SELF_CHECK_FORCE_FAIL does) makes that family fall back to its next variant with
// exactly one line on stderr, Auto then records the fallback, and its outputs still match the
// CPU reference; a family with no variant left stops the set-up. The validation layer is on
// (test_main fails a test on any message).
#include "tests/vk_harness.h"

#include "model/ops/detector_ops.h"
#include "model/ops/kernel_self_check.h"
#include "model/ref/ops_ref.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <set>
#include <string>

namespace haptic::test {
namespace {

constexpr double kU = 5.9604644775390625e-8;  // 2^-24

const ops::FamilyCheck& family(const ops::SelfCheck& s, const std::string& name) {
  for (const auto& f : s.families)
    if (f.family == name) return f;
  throw std::runtime_error("self-check has no family " + name);
}

size_t lines(const std::string& s) { return size_t(std::count(s.begin(), s.end(), '\n')); }

// Forgets the check's results after each test so the next starts from the device's defaults.
class SelfCheckTest : public testing::Test {
 protected:
  void SetUp() override { ops::forget_self_checks(); }
  void TearDown() override { ops::forget_self_checks(); }
  VkHarness h;
  bool cpu() const { return vk().info().cpu_kernels; }
};

TEST_F(SelfCheckTest, EveryFamilyPassesAsTheDeviceComes) {
  testing::internal::CaptureStderr();
  const ops::SelfCheck s = ops::run_self_check(h.dev, {});
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(err, "") << "no fallback, no line";
  // Again, with the pipelines made: what the check costs beyond pipelines a run creates anyway.
  const ops::SelfCheck again = ops::run_self_check(h.dev, {});
  std::printf("self-check on %s: %.1f ms, %.1f ms with its pipelines made\n", s.device.c_str(),
              s.ms, again.ms);
  ASSERT_EQ(s.families.size(), 6u);
  for (const auto& f : s.families) {
    std::printf("  %s\n", ops::describe(f).c_str());
    ASSERT_FALSE(f.tried.empty()) << f.family;
    // Variants the device cannot run (their shader did not run) are passed over, not failed.
    for (size_t i = 0; i + 1 < f.tried.size(); ++i) EXPECT_FALSE(f.tried[i].supported) << f.family;
    EXPECT_TRUE(f.tried.back().supported) << f.family;
    EXPECT_TRUE(f.tried.back().pass) << f.family;
    EXPECT_LT(f.tried.back().error_over_tolerance, 1.0);
    EXPECT_FALSE(f.tried.back().ran.empty()) << f.family;
  }
  const auto& info = vk().info();
  EXPECT_EQ(family(s, "matmul f32").used, cpu() ? "matmul_lanes" : "matmul_tiled");
  EXPECT_EQ(family(s, "matmul f32").used_shaders, cpu() ? "matmul_lp" : "matmul_tiled");
  EXPECT_EQ(family(s, "matmul f16w").used,
            info.coop_matmul_f16 ? "matmul_coop" : cpu() ? "matmul_lanes_f16w" : "matmul_tiled_f16w");
  EXPECT_EQ(family(s, "attention").used, cpu() ? "attention_rows" : "attention_generic");
  EXPECT_EQ(family(s, "conv").used, cpu() ? "conv_lanes" : "conv_tiled");
  // layernorm_rows needs a subgroup of 8 with arithmetic (SwiftShader's is 4).
  const bool ln_rows = cpu() && info.subgroup_size >= 8 && info.subgroup_arithmetic;
  EXPECT_EQ(family(s, "layernorm").used, ln_rows ? "layernorm_rows" : "layernorm");
  // mano_skin_lp binds MANO's correctives as 79356 RGBA32F texels (SwiftShader allows 65536).
  const bool mano_lp = cpu() && info.texel_buffers && info.max_texel_elements >= 79356;
  EXPECT_EQ(family(s, "mano").used, mano_lp ? "mano_skin_lp" : "mano_skin");
  EXPECT_EQ(ops::matmul_family(info, ops::MatmulKernel::Auto, false),
            cpu() ? ops::MatmulKernel::Lanes : ops::MatmulKernel::Tiled);
}

// The detector's conv family: each shape is the other's fallback.
TEST_F(SelfCheckTest, ForcedConvMismatchFallsBackToTheOtherShape) {
  const std::string bad = cpu() ? "conv_lanes" : "conv_tiled";
  testing::internal::CaptureStderr();
  const ops::SelfCheck s = ops::run_self_check(h.dev, {bad});
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(lines(err), 1u) << err;
  const std::string other = cpu() ? "conv_tiled" : "conv_lanes";
  EXPECT_NE(err.find("using " + other), std::string::npos) << err;
  EXPECT_EQ(family(s, "conv").used, other);
  EXPECT_EQ(ops::conv_family(vk().info(), ops::ConvKernel::Auto),
            cpu() ? ops::ConvKernel::Tiled : ops::ConvKernel::Lanes);
}

// The model's decoder-like shape on Auto after a forced matmul failure: the fallback kernel
// runs and agrees with the reference (tolerance as tests/test_ops_vk.cpp's matmuls).
TEST_F(SelfCheckTest, ForcedMatmulMismatchFallsBackAndStillMatches) {
  const std::string bad = cpu() ? "matmul_lanes" : "matmul_tiled";
  testing::internal::CaptureStderr();
  const ops::SelfCheck s = ops::run_self_check(h.dev, {bad});
  const std::string err = testing::internal::GetCapturedStderr();
  std::printf("stderr: %s", err.c_str());
  EXPECT_EQ(lines(err), 1u) << "exactly one line says so";
  EXPECT_NE(err.find(bad), std::string::npos);
  EXPECT_NE(err.find("using matmul_generic"), std::string::npos);
  const auto& f = family(s, "matmul f32");
  ASSERT_EQ(f.tried.size(), 2u);
  EXPECT_FALSE(f.tried[0].pass);
  EXPECT_TRUE(f.tried[1].pass);
  EXPECT_EQ(f.used, "matmul_generic");
  EXPECT_EQ(family(s, "matmul f16w").tried.size(), 1u) << "the other families are untouched";
  EXPECT_EQ(ops::matmul_family(vk().info(), ops::MatmulKernel::Auto, false), ops::MatmulKernel::Generic);
  // A forced kernel is still used as asked (the tests of each kernel keep testing it).
  EXPECT_EQ(ops::matmul_family(vk().info(), ops::MatmulKernel::Lanes, false), ops::MatmulKernel::Lanes);

  const int M = 24, N = 200, K = 96;
  auto X = random_floats(size_t(M) * K, 901), W = random_floats(size_t(N) * K, 902, -0.5f, 0.5f),
       b = random_floats(N, 903);
  std::vector<float> want(size_t(M) * N);
  ref::linear(X.data(), W.data(), b.data(), want.data(), M, N, K, ref::Act::None, nullptr);
  ops::Linear l;
  l.x = h.upload(X); l.w = h.upload(W); l.b = h.upload(b); l.y = h.zeros(want.size());
  l.M = M; l.N = N; l.K = K;
  h.rec.begin();
  ops::linear(h.gpu, l);
  h.rec.submit();
  const auto got = h.download(l.y, want.size());
  size_t over = 0;
  for (int m = 0; m < M; ++m)
    for (int n = 0; n < N; ++n) {
      double sabs = 0;
      for (int k = 0; k < K; ++k) sabs += std::abs(double(X[size_t(m) * K + k]) * W[size_t(n) * K + k]);
      const size_t i = size_t(m) * N + n;
      const double tol = 4 * std::sqrt(double(K)) * kU * sabs + 4 * kU * std::abs(want[i]) + 1e-30;
      if (!(std::abs(double(got[i]) - want[i]) <= tol)) ++over;
    }
  EXPECT_EQ(over, 0u);
  // Recorded through the fallback: the generic kernel's pipeline, not the lanes one.
  ops::forget_self_checks();
  EXPECT_EQ(ops::matmul_family(vk().info(), ops::MatmulKernel::Auto, false),
            cpu() ? ops::MatmulKernel::Lanes : ops::MatmulKernel::Tiled)
      << "forgetting restores the device's default";
}

TEST_F(SelfCheckTest, ForcedAttentionMismatchFallsBackAndStillMatches) {
  if (!cpu()) GTEST_SKIP() << "attention has one variant on GPUs (its failure is the next test's case)";
  testing::internal::CaptureStderr();
  const ops::SelfCheck s = ops::run_self_check(h.dev, {"attention_rows"});
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(lines(err), 1u);
  EXPECT_NE(err.find("using attention_generic"), std::string::npos) << err;
  EXPECT_EQ(family(s, "attention").used, "attention_generic");
  // Outputs through the fallback: convex combinations of V within 8·√dh·u·max|v|·(1+max|logit|).
  const int heads = 4, dh = 64, Lq = 9, Lk = 33, inner = heads * dh;
  auto q = random_floats(size_t(Lq) * inner, 911, -2.f, 2.f), kk = random_floats(size_t(Lk) * inner, 912, -2.f, 2.f),
       vv = random_floats(size_t(Lk) * inner, 913, -2.f, 2.f);
  const float scale = 1.f / std::sqrt(float(dh));
  std::vector<float> want(size_t(Lq) * inner);
  ref::attention(q.data(), inner, kk.data(), inner, vv.data(), inner, want.data(), inner, 1, heads, Lq, Lk, dh, scale);
  ops::Attention a;
  a.q = h.upload(q); a.k = h.upload(kk); a.v = h.upload(vv); a.o = h.zeros(want.size());
  a.heads = heads; a.Lq = Lq; a.Lk = Lk; a.dh = dh; a.scale = scale;
  h.rec.begin();
  ops::attention(h.gpu, a);
  h.rec.submit();
  const double tol = 8 * std::sqrt(double(dh)) * kU * 2.0 * (1 + 4 * std::sqrt(double(dh)));
  EXPECT_LE(max_abs_diff(h.download(a.o, want.size()), want), tol);
}

TEST_F(SelfCheckTest, ForcedLayerNormMismatchFallsBackAndStillMatches) {
  if (!cpu()) GTEST_SKIP() << "layernorm has one variant on GPUs (its failure is NoVariantLeft's case)";
  testing::internal::CaptureStderr();
  const ops::SelfCheck s = ops::run_self_check(h.dev, {"layernorm_rows"});
  const std::string err = testing::internal::GetCapturedStderr();
  if (!family(s, "layernorm").tried[0].supported)
    GTEST_SKIP() << "not supported: layernorm_rows on " << vk().info().name << " (ran "
                 << family(s, "layernorm").tried[0].ran << ")";
  EXPECT_EQ(lines(err), 1u);
  EXPECT_NE(err.find("using layernorm"), std::string::npos) << err;
  EXPECT_EQ(family(s, "layernorm").used, "layernorm");
  // Through the fallback: normalised values are O(3), mean and variance sums of `cols` terms
  // (the bound test_ops_vk states for both kernels).
  const int rows = 5, cols = 1280;
  auto x = random_floats(size_t(rows) * cols, 921, -3.f, 5.f), g = random_floats(cols, 922),
       b = random_floats(cols, 923);
  std::vector<float> want(x.size());
  ref::layernorm(x.data(), g.data(), b.data(), want.data(), rows, cols, 1e-6f);
  auto sx = h.upload(x), sg = h.upload(g), sb = h.upload(b), sy = h.zeros(x.size());
  h.rec.begin();
  ops::layernorm(h.gpu, sx, sg, sb, sy, rows, cols, 1e-6f);
  h.rec.submit();
  const double tol = 2 * std::sqrt(double(cols)) * kU * 4.0 + 8 * kU * max_abs(want);
  EXPECT_LE(max_abs_diff(h.download(sy, want.size()), want), tol);
}

// The MANO family: a disagreeing lp kernel leaves the generic one to every ManoVk built after.
TEST_F(SelfCheckTest, ForcedManoMismatchFallsBackToTheGenericKernel) {
  if (!cpu()) GTEST_SKIP() << "mano has one variant on GPUs (mano_skin)";
  testing::internal::CaptureStderr();
  const ops::SelfCheck s = ops::run_self_check(h.dev, {"mano_skin_lp"});
  const std::string err = testing::internal::GetCapturedStderr();
  const auto& f = family(s, "mano");
  if (!f.tried[0].supported)
    GTEST_SKIP() << "not supported: mano_skin_lp on " << vk().info().name << " (ran " << f.tried[0].ran << ")";
  EXPECT_EQ(lines(err), 1u) << err;
  EXPECT_NE(err.find("using mano_skin"), std::string::npos) << err;
  EXPECT_EQ(f.used, "mano_skin");
  EXPECT_EQ(f.used_shaders, "mano_gather, mano_pose, mano_skin");
  EXPECT_FALSE(ops::checked_mano_lp(vk().info(), true));
}

TEST_F(SelfCheckTest, F16WeightsFallBackToGenericWithOneLine) {
  const std::string first = cpu() ? "matmul_lanes_f16w" : "matmul_tiled_f16w";
  std::set<std::string> bad = {first};
  if (vk().info().coop_matmul_f16) bad.insert("matmul_coop");
  testing::internal::CaptureStderr();
  const ops::SelfCheck s = ops::run_self_check(h.dev, bad);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(lines(err), 1u) << "one line per family that fell back: " << err;
  EXPECT_EQ(family(s, "matmul f16w").used, "matmul_generic_f16w");
  EXPECT_EQ(ops::matmul_family(vk().info(), ops::MatmulKernel::Auto, true), ops::MatmulKernel::Generic);
  EXPECT_EQ(ops::matmul_family(vk().info(), ops::MatmulKernel::Auto, false),
            cpu() ? ops::MatmulKernel::Lanes : ops::MatmulKernel::Tiled);
}

TEST_F(SelfCheckTest, NoVariantLeftStopsTheSetUp) {
  try {
    ops::run_self_check(h.dev, {"layernorm_rows", "layernorm"});
    FAIL() << "a family with no agreeing kernel must stop the set-up";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("no layernorm kernel agrees with the CPU reference"), std::string::npos) << m;
    EXPECT_NE(m.find("--backend cpu"), std::string::npos) << m;
  }
}

// HAPTIC_SELF_CHECK_FORCE_FAIL reaches the check a device set-up runs (ops::Device with
// options opens its own context, as the network does), and the result is cached per device.
TEST_F(SelfCheckTest, EnvironmentForcesTheFailureAtDeviceSetUp) {
  const std::string bad = cpu() ? "matmul_lanes" : "matmul_tiled";
  ASSERT_EQ(setenv("HAPTIC_SELF_CHECK_FORCE_FAIL", ("nonexistent," + bad).c_str(), 1), 0);
  testing::internal::CaptureStderr();
  hvk::ContextOptions o;
  o.device_index = vk().info().index;
  auto d = std::make_unique<ops::Device>(o);
  const std::string err = testing::internal::GetCapturedStderr();
  unsetenv("HAPTIC_SELF_CHECK_FORCE_FAIL");
  std::printf("stderr: %s", err.c_str());
  EXPECT_EQ(lines(err), 1u);
  EXPECT_NE(err.find(bad + " fails"), std::string::npos) << err;
  const ops::SelfCheck& s = ops::self_check(*d);
  EXPECT_EQ(family(s, "matmul f32").used, "matmul_generic");
  EXPECT_EQ(&s, &ops::self_check(*d)) << "cached: the second call runs nothing";
  EXPECT_EQ(ops::matmul_family(d->ctx().info(), ops::MatmulKernel::Auto, false), ops::MatmulKernel::Generic);
}

}  // namespace
}  // namespace haptic::test
