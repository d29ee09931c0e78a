// The CPU path's GEMM libraries against a double-precision product, and the per-machine table
// that chooses among them (model/ref/gemm_table.h): measured once, shared through its file.
#include "model/ref/gemm.h"
#include "model/ref/gemm_table.h"
#include "testutil.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <thread>

namespace haptic {
namespace {

using ref::GemmBackend;
constexpr double kEps = 1.1920929e-7;

std::vector<GemmBackend> available() {
  std::vector<GemmBackend> v;
  for (GemmBackend b : ref::kAllGemmBackends)
    if (ref::gemm_backend_available(b)) v.push_back(b);
  return v;
}

struct Case {
  int M, N, K, pad;  // pad: extra elements per row of X, W and Y (strided operands)
  float beta;
};

TEST(GemmBackends, EveryLibraryMatchesDouble) {
  // Odd sizes on every side, a decoder-like 8-row product, and ones large enough for the
  // OpenMP split (gemm_openblas.cpp) with blocks that do not fall on 16 columns.
  const std::vector<Case> cases = {{1, 1, 1, 0, 0.f},      {7, 33, 19, 3, 0.f},
                                   {8, 1000, 64, 0, 1.f},  {37, 300, 70, 5, 1.f},
                                   {130, 45, 513, 1, 0.f}, {257, 129, 96, 0, 0.5f}};
  ASSERT_FALSE(available().empty());
  for (const Case& c : cases) {
    const int ldx = c.K + c.pad, ldw = c.K + c.pad, ldy = c.N + c.pad;
    const auto x = test::random_floats(size_t(c.M) * ldx, 1), w = test::random_floats(size_t(c.N) * ldw, 2),
               y0 = test::random_floats(size_t(c.M) * ldy, 3);
    std::vector<double> exact(size_t(c.M) * c.N), mag(exact.size());
    for (int m = 0; m < c.M; ++m)
      for (int n = 0; n < c.N; ++n) {
        double s = double(c.beta) * y0[size_t(m) * ldy + n], a = std::abs(s);
        for (int k = 0; k < c.K; ++k) {
          const double p = double(x[size_t(m) * ldx + k]) * w[size_t(n) * ldw + k];
          s += p;
          a += std::abs(p);
        }
        exact[size_t(m) * c.N + n] = s;
        mag[size_t(m) * c.N + n] = a;
      }
    for (GemmBackend b : available())
    for (bool serial : {false, true}) {
      if (!ref::gemm_backend_runs(b, serial)) continue;
      SCOPED_TRACE(std::string(ref::gemm_backend_name(b)) + (serial ? " serial " : " threaded ") +
                   std::to_string(c.M) + "x" + std::to_string(c.N) + "x" + std::to_string(c.K));
      std::vector<float> y = y0;
      ref::gemm_nt_on(b, serial, x.data(), ldx, w.data(), ldw, y.data(), ldy, c.M, c.N, c.K, c.beta);
      for (int m = 0; m < c.M; ++m) {
        for (int n = 0; n < c.N; ++n) {
          // Any order of K+1 float additions: |error| ≤ (K+1)·u·Σ|terms|, allowed 2x.
          const size_t i = size_t(m) * c.N + n;
          ASSERT_NEAR(y[size_t(m) * ldy + n], exact[i], 2 * (c.K + 1) * kEps * mag[i] + 1e-30)
              << m << "," << n;
        }
        for (int n = c.N; n < ldy; ++n)  // the padding between rows is never written
          ASSERT_EQ(y[size_t(m) * ldy + n], y0[size_t(m) * ldy + n]) << m << "," << n;
      }
    }
  }
}

TEST(GemmBackends, NamesRoundTrip) {
  for (GemmBackend b : ref::kAllGemmBackends) {
    GemmBackend back;
    ASSERT_TRUE(ref::gemm_backend_from_name(ref::gemm_backend_name(b), back));
    EXPECT_EQ(back, b);
    EXPECT_FALSE(ref::gemm_backend_version(b).empty());
  }
  GemmBackend b;
  EXPECT_FALSE(ref::gemm_backend_from_name("cublas", b));
  EXPECT_TRUE(ref::gemm_backend_available(GemmBackend::OpenBlas));
}

TEST(GemmBackends, SmallProductsRunOnOneThread) {
  EXPECT_TRUE(ref::gemm_runs_serial(8, 1536, 1024));    // the decoder's per-token products
  EXPECT_FALSE(ref::gemm_runs_serial(3072, 1280, 1280));  // the ViT's
  // One mode per key: 3000 and 4096 rows share a key, so they share the mode.
  EXPECT_EQ(ref::gemm_runs_serial(3000, 64, 64), ref::gemm_runs_serial(4096, 64, 64));
  EXPECT_FALSE(ref::gemm_backend_runs(GemmBackend::Blis, true));
  EXPECT_TRUE(ref::gemm_backend_runs(GemmBackend::OpenBlas, true));
}

TEST(GemmTable, ShapeKeyRoundsRowsUp) {
  EXPECT_EQ(ref::GemmTable::shape_key(3072, 3840, 1280), "m4096_n3840_k1280");
  EXPECT_EQ(ref::GemmTable::shape_key(8, 512, 1024), "m8_n512_k1024");
  EXPECT_EQ(ref::GemmTable::shape_key(5, 7, 9), "m8_n7_k9");
  EXPECT_EQ(ref::GemmTable::shape_key(1, 7, 9), "m1_n7_k9");
}

nlohmann::json read_json(const std::string& path) {
  std::ifstream f(path);
  return nlohmann::json::parse(f);
}

TEST(GemmTable, MeasuresOnceAndSharesThroughItsFile) {
  test::TempDir dir;
  const std::string path = dir / "sub/gemm.json";  // the folder is created
  ref::GemmTable a(path, "machine A");
  const GemmBackend pick = a.pick(8, 96, 64);
  EXPECT_TRUE(ref::gemm_backend_available(pick));
  EXPECT_EQ(a.pick(7, 96, 64), pick);  // the same key (8 rows)
  EXPECT_EQ(a.measured_here(), 1);
  const nlohmann::json j = read_json(path);
  EXPECT_EQ(j.at("machine"), "machine A");
  const auto& e = j.at("shapes").at("m8_n96_k64");
  EXPECT_EQ(e.at("backend"), ref::gemm_backend_name(pick));
  EXPECT_EQ(e.at("measured_m"), 8);
  size_t runs = 0;  // a small product: every library that runs on one thread
  for (GemmBackend l : available()) runs += ref::gemm_backend_runs(l, ref::gemm_runs_serial(8, 96, 64));
  EXPECT_EQ(e.at("gflops").size(), runs);
  for (const auto& [lib, g] : e.at("gflops").items()) EXPECT_GT(g.get<double>(), 0.0) << lib;

  // Another process on this machine takes the choice from the file.
  ref::GemmTable b(path, "machine A");
  EXPECT_EQ(b.pick(8, 96, 64), pick);
  EXPECT_EQ(b.measured_here(), 0);
  // A file written under another machine key is measured again (and rewritten under this one).
  ref::GemmTable c(path, "machine B");
  c.pick(8, 96, 64);
  EXPECT_EQ(c.measured_here(), 1);
  EXPECT_EQ(read_json(path).at("machine"), "machine B");
}

TEST(GemmTable, UnreadableOrForeignEntriesAreMeasuredAgain) {
  test::TempDir dir;
  const std::string path = dir / "gemm.json";
  {
    std::ofstream(path) << "{not json";
  }
  ref::GemmTable a(path, "m");
  a.pick(4, 40, 24);
  EXPECT_EQ(a.measured_here(), 1);
  EXPECT_NO_THROW(read_json(path));  // rewritten whole
  // An entry naming a library this build does not know is measured, not trusted.
  nlohmann::json j = read_json(path);
  j["shapes"]["m4_n40_k24"]["backend"] = "cublas";
  std::ofstream(path) << j.dump();
  ref::GemmTable b(path, "m");
  EXPECT_TRUE(ref::gemm_backend_available(b.pick(4, 40, 24)));
  EXPECT_EQ(b.measured_here(), 1);
}

TEST(GemmTable, RacingTablesMeasureOnce) {
  test::TempDir dir;
  const std::string path = dir / "gemm.json";
  ref::GemmTable a(path, "m"), b(path, "m");
  GemmBackend pa, pb;
  // The file lock (flock, per open file) serialises them as it does two processes.
  std::thread ta([&] { pa = a.pick(16, 128, 64); }), tb([&] { pb = b.pick(16, 128, 64); });
  ta.join();
  tb.join();
  EXPECT_EQ(pa, pb);
  EXPECT_EQ(a.measured_here() + b.measured_here(), 1);
}

TEST(GemmTable, InMemoryWithoutAFile) {
  ref::GemmTable t("", "m");
  const GemmBackend p = t.pick(2, 16, 16);
  EXPECT_EQ(t.pick(2, 16, 16), p);
  EXPECT_EQ(t.measured_here(), 1);
  EXPECT_EQ(t.entries().size(), 1u);
}

}  // namespace
}  // namespace haptic
