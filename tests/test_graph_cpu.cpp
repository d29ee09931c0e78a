// The detector CPU executor: the fast path (fused plan, GEMM / im2col / vectorised depthwise,
// fused epilogues) against the plain path (unfused plan, model/ref/conv_ref.h loops), op by op
// on the real shapes of the palm and landmark graphs and on odd sizes, then whole graphs
// (hand-built ones always, the four MediaPipe models where they are installed).
//
// Tolerance for one conv: both paths sum the same K products in float32 in different orders,
// so each is within about K·eps·Σ|xᵢwᵢ| of the exact sum and they differ by at most twice
// that. Σ|xᵢwᵢ| (plus |bias| and |residual|) is computed per element by running the plain
// conv on |x| and |w|; the epilogue's ReLU6 / PReLU have slope ≤ max(1, |alpha|) ≤ 1 here.
#include "model/detector/cpu_pool.h"
#include "model/detector/graph_cpu.h"
#include "model/ref/conv_ref.h"
#include "tests/detector_testgraphs.h"
#include "tests/testutil.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <atomic>
#include <string>
#include <thread>
#include <vector>

namespace haptic {
namespace {

using detector::CpuPath;
using detector::GraphCpu;
using test::Builder;
using tflite::Activation;
using tflite::OpType;
using tflite::Padding;

constexpr double kEps = 1.1920929e-7;

struct ConvSpec {
  int h, w, i, o, k, s;
  Padding p;
  Activation act;
  bool depthwise;
  bool residual_prelu;  // conv → ADD(input) → PRELU (stride 1, same channels); else → PRELU
};

std::string name(const ConvSpec& c) {
  return std::string(c.depthwise ? "dw " : "conv ") + std::to_string(c.h) + "x" +
         std::to_string(c.w) + "x" + std::to_string(c.i) + "->" + std::to_string(c.o) + " k" +
         std::to_string(c.k) + " s" + std::to_string(c.s) +
         (c.p == Padding::Same ? " SAME" : " VALID") + (c.residual_prelu ? " +add+prelu" : " +prelu");
}

// A one-block graph: conv (or dw) with bias and its fused activation, then either
// ADD(the block input) and PRELU, or PRELU alone; alpha in [−1, 1].
tflite::Model conv_block(const ConvSpec& c) {
  Builder b;
  const int o = c.depthwise ? c.i : c.o;
  const auto ay = ref::tflite_axis(c.h, c.k, c.s, c.p), ax = ref::tflite_axis(c.w, c.k, c.s, c.p);
  const int x = b.act({1, c.h, c.w, c.i}, "input_1");
  const int y = b.act({1, ay.out, ax.out, o});
  const int w = c.depthwise ? b.weights({1, c.k, c.k, c.i}) : b.weights({o, c.k, c.k, c.i});
  auto& op = b.op(c.depthwise ? OpType::DepthwiseConv2D : OpType::Conv2D, {x, w, b.weights({o})}, y);
  op.padding = c.p, op.stride_h = op.stride_w = c.s, op.activation = c.act;
  int last = y;
  if (c.residual_prelu) {
    const int a = b.act({1, ay.out, ax.out, o});
    b.op(OpType::Add, {y, x}, a);
    last = a;
  }
  const int p = b.act({1, ay.out, ax.out, o}, "Identity");
  b.op(OpType::PRelu, {last, b.weights({1, 1, o})}, p);
  b.m.inputs = {x};
  b.m.outputs = {p};
  return b.m;
}

void check_block(const ConvSpec& c, int batch) {
  SCOPED_TRACE(name(c) + " batch " + std::to_string(batch));
  const auto m = conv_block(c);
  GraphCpu fast(m, batch, CpuPath::Fast), plain(m, batch, CpuPath::Plain);
  ASSERT_EQ(fast.plan().steps.size(), 1u);  // everything folded into the conv
  const auto x = test::random_floats(fast.input_size(), 77 + c.h * 31 + c.i);
  fast.run(x.data());
  plain.run(x.data());
  // Σ|terms| per element: the plain graph on |x| with |w|, |bias|, alpha 1 (PReLU then is
  // the identity on the non-negative sums) and ReLU6 dropped; residual |x| added by the ADD.
  auto ma = m;
  for (auto& t : ma.tensors)
    for (auto& v : t.f32) v = std::abs(v);
  for (auto& t : ma.tensors)
    if (t.shape == std::vector<int32_t>{1, 1, t.shape.back()} && t.is_const())
      std::fill(t.f32.begin(), t.f32.end(), 1.f);
  ma.ops[0].activation = Activation::None;
  GraphCpu scale_g(ma, batch, CpuPath::Plain);
  std::vector<float> xa(x.size());
  for (size_t i = 0; i < x.size(); ++i) xa[i] = std::abs(x[i]);
  scale_g.run(xa.data());
  const auto a = fast.output(0), b = plain.output(0), sc = scale_g.output(0);
  ASSERT_EQ(a.size(), b.size());
  const int K = c.k * c.k * (c.depthwise ? 1 : c.i) + 2;  // + bias + residual
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double tol = 2.0 * (K + 4) * kEps * sc[i] + 1e-30;
    ASSERT_LE(std::abs(double(a[i]) - b[i]), tol) << "element " << i << ": " << a[i] << " vs " << b[i];
    worst = std::max(worst, std::abs(double(a[i]) - b[i]) / tol);
  }
  ::testing::Test::RecordProperty(name(c), std::to_string(worst));
}

TEST(GraphCpu, ConvBlocksOnThePalmShapes) {
  for (int batch : {1, 2}) {
    check_block({192, 192, 3, 32, 5, 2, Padding::Same, Activation::None, false, false}, batch);  // stem
    check_block({96, 96, 32, 32, 5, 1, Padding::Same, Activation::None, true, true}, batch);
    check_block({96, 96, 32, 32, 1, 1, Padding::Valid, Activation::None, false, true}, batch);
    check_block({96, 96, 32, 32, 5, 2, Padding::Same, Activation::None, true, false}, batch);
    check_block({48, 48, 32, 64, 1, 1, Padding::Valid, Activation::None, false, false}, batch);
    check_block({24, 24, 128, 128, 1, 1, Padding::Valid, Activation::None, false, true}, batch);
    check_block({12, 12, 256, 256, 5, 1, Padding::Same, Activation::None, true, true}, batch);
    check_block({6, 6, 256, 256, 1, 1, Padding::Valid, Activation::None, false, true}, batch);
    check_block({12, 12, 256, 108, 1, 1, Padding::Same, Activation::None, false, false}, batch);
    check_block({24, 24, 128, 2, 1, 1, Padding::Same, Activation::None, false, false}, batch);
  }
}

TEST(GraphCpu, ConvBlocksOnTheLandmarkShapes) {
  for (int batch : {1, 2}) {
    check_block({224, 224, 3, 24, 3, 2, Padding::Same, Activation::Relu6, false, false}, batch);  // stem
    check_block({112, 112, 24, 64, 1, 1, Padding::Valid, Activation::Relu6, false, false}, batch);
    check_block({112, 112, 64, 64, 3, 2, Padding::Same, Activation::Relu6, true, false}, batch);
    check_block({56, 56, 144, 144, 5, 2, Padding::Same, Activation::Relu6, true, false}, batch);
    check_block({28, 28, 40, 40, 1, 1, Padding::Valid, Activation::None, false, true}, batch);
    check_block({7, 7, 1152, 192, 1, 1, Padding::Valid, Activation::None, false, false}, batch);
    check_block({7, 7, 1152, 1152, 3, 1, Padding::Same, Activation::Relu6, true, true}, batch);
  }
}

TEST(GraphCpu, ConvBlocksOnOddSizes) {
  for (Padding p : {Padding::Same, Padding::Valid})
    for (int k : {1, 3, 5})
      for (int s : {1, 2})
        for (auto [h, w] : {std::pair{7, 5}, std::pair{8, 6}, std::pair{9, 11}}) {
          check_block({h, w, 3, 5, k, s, p, Activation::Relu6, false, false}, 1);
          check_block({h, w, 7, 7, k, s, p, Activation::None, true, s == 1 && p == Padding::Same}, 3);
          if (s == 1 && p == Padding::Same)
            check_block({h, w, 6, 6, k, s, p, Activation::Relu, false, true}, 2);
        }
}

TEST(GraphCpu, PoolRunsEveryIndexOnce) {
  // Many short jobs back to back (as a graph's steps are), from two threads at once: each
  // index of each job runs exactly once whichever thread claims it.
  auto jobs = [](int seed, bool* ok) {
    for (int j = 0; j < 300; ++j) {
      const long n = 1 + (j * 37 + seed) % 97;
      std::vector<std::atomic<int>> hits(static_cast<size_t>(n));
      detector::parallel_for(n, [&](long i) { hits[size_t(i)].fetch_add(1); });
      for (auto& h : hits)
        if (h.load() != 1) *ok = false;
    }
  };
  bool ok1 = true, ok2 = true;
  std::thread other(jobs, 5, &ok2);
  jobs(0, &ok1);
  other.join();
  EXPECT_TRUE(ok1);
  EXPECT_TRUE(ok2);
  EXPECT_GE(detector::pool_threads(), 1);
  // Nested: the inner loops run serially inside each outer index, every pair exactly once.
  std::vector<std::atomic<int>> pairs(static_cast<size_t>(13 * 17));
  detector::parallel_for(13, [&](long i) {
    detector::parallel_for(17, [&](long j) { pairs[size_t(i * 17 + j)].fetch_add(1); });
  });
  for (auto& h : pairs) EXPECT_EQ(h.load(), 1);
}

TEST(GraphCpu, MaxPoolFastMatchesPlain) {
  // Max is exact: the fast pool must equal the plain one bit for bit, padding included.
  for (auto [h, w, k, s, p] : {std::tuple{96, 96, 2, 2, Padding::Same}, std::tuple{7, 5, 3, 2, Padding::Same},
                               std::tuple{8, 6, 2, 2, Padding::Valid}, std::tuple{9, 9, 3, 1, Padding::Same}}) {
    Builder b;
    const auto ay = ref::tflite_axis(h, k, s, p), ax = ref::tflite_axis(w, k, s, p);
    const int x = b.act({1, h, w, 5}, "input_1"), y = b.act({1, ay.out, ax.out, 5}, "Identity");
    auto& op = b.op(OpType::MaxPool2D, {x}, y);
    op.padding = p, op.stride_h = op.stride_w = s, op.filter_h = op.filter_w = k;
    b.m.inputs = {x};
    b.m.outputs = {y};
    GraphCpu fast(b.m, 2, CpuPath::Fast), plain(b.m, 2, CpuPath::Plain);
    const auto in = test::random_floats(fast.input_size(), 31 + h, -2.f, -1.f);  // all < 0
    fast.run(in.data());
    plain.run(in.data());
    const auto a = fast.output(0), c = plain.output(0);
    ASSERT_EQ(std::vector<float>(a.begin(), a.end()), std::vector<float>(c.begin(), c.end())) << h << "x" << w;
  }
}

// Whole graphs: fast against plain, as max |fast − plain| / max |plain| per output. Through
// tens of layers the per-op rounding (≲ K·eps relative, K ≤ 1200) compounds; 1e-4 relative is
// the accuracy the whole detector must keep against the independent runner anyway.
void expect_graphs_agree(const tflite::Model& m, int batch, double rel_tol, uint64_t seed) {
  GraphCpu fast(m, batch, CpuPath::Fast), plain(m, batch, CpuPath::Plain);
  const auto x = test::random_floats(fast.input_size(), seed, 0.f, 1.f);  // images in [0, 1]
  fast.run(x.data());
  plain.run(x.data());
  ASSERT_EQ(fast.output_count(), plain.output_count());
  for (int k = 0; k < fast.output_count(); ++k) {
    const auto a = fast.output(k), b = plain.output(k);
    ASSERT_EQ(fast.output_dims(k), plain.output_dims(k));
    ASSERT_EQ(fast.output_dims(k)[0], batch);
    const std::vector<float> va(a.begin(), a.end()), vb(b.begin(), b.end());
    const double rel = test::max_abs_diff(va, vb) / std::max(test::max_abs(vb), 1e-30);
    EXPECT_LE(rel, rel_tol) << m.where << " output " << k;
    ::testing::Test::RecordProperty(m.where + " output " + std::to_string(k), std::to_string(rel));
    std::printf("%s batch %d output %d: max|fast-plain|/max|plain| = %.3g\n", m.where.c_str(), batch, k, rel);
  }
}

TEST(GraphCpu, HandBuiltGraphsFastMatchesPlain) {
  for (int batch : {1, 3}) {
    expect_graphs_agree(test::palm_like(), batch, 1e-5, 500 + batch);
    expect_graphs_agree(test::landmark_like(), batch, 1e-5, 600 + batch);
  }
}

TEST(GraphCpu, BatchIsPerImage) {
  // Image 1 of a batch of 3 gives what it gives alone (up to the GEMM's blocking, which may
  // order a sum differently for another M: 1e-5 of the output's range).
  const auto m = test::palm_like();
  GraphCpu one(m, 1), three(m, 3);
  const auto x = test::random_floats(three.input_size(), 900, 0.f, 1.f);
  three.run(x.data());
  one.run(x.data() + one.input_size());
  const auto a = one.output(0), b = three.output(0);
  const std::vector<float> va(a.begin(), a.end()), vb(b.begin() + a.size(), b.begin() + 2 * a.size());
  EXPECT_LE(test::max_abs_diff(va, vb), 1e-5 * test::max_abs(va));
  EXPECT_GT(test::max_abs(va), 0.0);
  // A plan for 3 run on its first 2 images gives their outputs, with dims for 2.
  three.run(x.data() + one.input_size(), 2);
  EXPECT_EQ(three.output_dims(0), (std::vector<int>{2, 56, 1}));
  ASSERT_EQ(three.output(0).size(), 2 * a.size());
  const std::vector<float> vc(three.output(0).begin(), three.output(0).begin() + a.size());
  EXPECT_LE(test::max_abs_diff(va, vc), 1e-5 * test::max_abs(va));
  EXPECT_THROW(three.run(x.data(), 4), std::invalid_argument);
  // With ≥ as many images as threads each thread runs whole images (no split rows): the same
  // sums in the same order as one image alone, so bit for bit equal.
  three.run(x.data());
  for (int i = 0; i < 3; ++i) {
    one.run(x.data() + size_t(i) * one.input_size());
    const auto o = one.output(0), t = three.output(0);
    if (detector::pool_threads() > 1 && detector::pool_threads() <= 3) {
      for (size_t k = 0; k < o.size(); ++k) ASSERT_EQ(o[k], t[size_t(i) * o.size() + k]) << i << " " << k;
    }
  }
}

struct RealModel {
  const char* name;
  double mmacs;  // multiply-adds (millions) as DETECTOR.md §2 measured them from the file
};

class RealModels : public ::testing::TestWithParam<RealModel> {};

TEST_P(RealModels, PlanShapesAndFastMatchesPlain) {
  const RealModel rm = GetParam();
  HAPTIC_REQUIRE_DETECTOR_MODEL(path, std::string(rm.name) + ".tflite");
  const tflite::Model m = tflite::read_tflite(path);
  const auto p = detector::plan_graph(m, 2);
  // Shape inference reproduces the study's count of the graph's work (to its 0.1 M rounding).
  EXPECT_NEAR(double(p.macs()) / 2 / 1e6, rm.mmacs, 0.06) << rm.name;
  // Whole graph, batch 2: the fast path within 1e-5 of the range of each output of the plain
  // one (measured ≲ 1e-6; per-op rounding compounds over ~60–140 ops).
  expect_graphs_agree(m, 2, 1e-5, 1234);
  // A batch of 6 (whole images per thread when the pool has 2..6 threads) gives each image
  // exactly what it gives alone: every sum is the same, in the same order.
  GraphCpu six(m, 6), one(m, 1);
  const auto x = test::random_floats(six.input_size(), 99, 0.f, 1.f);
  six.run(x.data());
  for (int i = 0; i < 6; ++i) {
    one.run(x.data() + size_t(i) * one.input_size());
    for (int k = 0; k < one.output_count(); ++k) {
      const auto o = one.output(k), b = six.output(k);
      for (size_t j = 0; j < o.size(); ++j)
        ASSERT_EQ(o[j], b[size_t(i) * o.size() + j]) << rm.name << " image " << i << " output " << k;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Detector, RealModels,
                         ::testing::Values(RealModel{"palm_detection_full", 337.3},
                                           RealModel{"palm_detection_lite", 283.2},
                                           RealModel{"hand_landmark_full", 331.0},
                                           RealModel{"hand_landmark_lite", 145.6}),
                         [](const auto& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace haptic
