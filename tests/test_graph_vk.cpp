// The detector graphs on Vulkan (model/detector/graph_vk.h) against the CPU executor
// (model/detector/graph_cpu.h) on the same plan: the hand-built palm- and landmark-like graphs
// always, the four MediaPipe Hands models where they are installed ($HAPTIC_MODELS, else
// /work/models; with CI=true a missing file fails). Both sides use the file's fp16 weights
// widened to float32 and sum in float32, in different orders.
//
// Tolerance, per output: max |vulkan − cpu| / max |cpu| ≤ 1e-4. Each conv's sum differs by
// ≲ 4·√K·u·Σ|x·w| (test_conv_vk.cpp, K ≤ 1152 → ≲ 8e-6 of Σ|x·w| per layer, and typically
// 10× less); through the ~40 layers of a path these compound to a few 1e-5 of the output's
// range at most, and 1e-4 relative is the accuracy the detector must keep against the
// independent runner anyway (issue 14). Dropping one layer's bias or using symmetric padding
// moves outputs by percent.
//
// The timings printed (ms per image, lavapipe with LP_NUM_THREADS as ctest sets it, vs the
// CPU path's fast executor with OMP_NUM_THREADS) are informational: on a shared machine the
// CPU path's OpenMP threads suffer most from other load, so compare with
// tools/detector_graph_run --repeat. HAPTIC_DETECTOR_PROFILE=1 adds the device time per
// operator type (and =2 per step, with GMAC/s) from the recorder's timestamps.
#include "model/detector/graph_cpu.h"
#include "model/detector/graph_vk.h"
#include "model/io/array.h"
#include "tests/detector_testgraphs.h"
#include "tests/vk_harness.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>

namespace haptic::test {
namespace {

using detector::CpuPath;
using detector::GraphCpu;
using detector::GraphVk;
using tflite::OpType;
using tflite::Padding;

// The hand-built graphs carry float32 constants; the models' are fp16. Rounding them to fp16
// first gives both backends the same values, as with the real files.
tflite::Model with_f16_constants(tflite::Model m) {
  for (auto& t : m.tensors)
    if (t.kind == tflite::Tensor::Kind::ConstF32) {
      t.f16.resize(t.f32.size());
      for (size_t i = 0; i < t.f32.size(); ++i) t.f16[i] = float_to_half(t.f32[i]);
      t.f32.clear();
      t.kind = tflite::Tensor::Kind::ConstF16;
    }
  return m;
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// Runs both backends on the same images; returns the worst relative error over the outputs.
double compare(const tflite::Model& m, int batch, uint64_t seed, ops::ConvKernel kernel,
               bool timing = false) {
  VkHarness h;
  GraphCpu cpu(m, batch, CpuPath::Fast);
  GraphVk vk(m, h.dev, batch, kernel);
  EXPECT_EQ(vk.input_size(), cpu.input_size());
  const auto x = random_floats(cpu.input_size(), seed, 0.f, 1.f);  // RGB in [0, 1]
  cpu.run(x.data());
  vk.run(x.data());
  EXPECT_EQ(vk.output_count(), cpu.output_count());
  double worst = 0;
  for (int k = 0; k < cpu.output_count(); ++k) {
    EXPECT_EQ(vk.output_dims(k), cpu.output_dims(k));
    const auto a = vk.output(k), b = cpu.output(k);
    const std::vector<float> va(a.begin(), a.end()), vb(b.begin(), b.end());
    const double range = max_abs(vb);
    const double rel = max_abs_diff(va, vb) / std::max(range, 1e-30);
    EXPECT_GT(range, 0.0) << m.where << " output " << k << " is all zeros";
    EXPECT_LE(rel, 1e-4) << m.where << " batch " << batch << " output " << k;
    std::printf("%s batch %d output %d: max|vk-cpu|/max|cpu| = %.3g (max|cpu| %.3g)\n",
                m.where.c_str(), batch, k, rel, range);
    worst = std::max(worst, rel);
  }
  if (timing) {
    const int reps = 5;
    auto t0 = std::chrono::steady_clock::now();
    for (int r = 0; r < reps; ++r) cpu.run(x.data());
    const double cpu_ms = ms_since(t0) / reps / batch;
    t0 = std::chrono::steady_clock::now();
    for (int r = 0; r < reps; ++r) vk.run(x.data());
    const double vk_ms = ms_since(t0) / reps / batch;
    if (std::getenv("HAPTIC_DETECTOR_PROFILE")) {
      auto t1 = std::chrono::steady_clock::now();
      vk.set_input(x.data());
      const double in_ms = ms_since(t1);
      t1 = std::chrono::steady_clock::now();
      h.rec.begin();
      vk.record();
      const double rec_ms = ms_since(t1);
      t1 = std::chrono::steady_clock::now();
      h.rec.submit();
      const double sub_ms = ms_since(t1);
      t1 = std::chrono::steady_clock::now();
      vk.fetch_outputs();
      std::printf("  input %.2f ms, record %.2f ms, submit %.2f ms, outputs %.2f ms\n", in_ms, rec_ms,
                  sub_ms, ms_since(t1));
      h.rec.set_profiling(true);
      vk.run(x.data());
      std::map<std::string, double> by_label;
      for (const auto& t : h.rec.timings()) by_label[t.label] += t.us / 1000;
      for (const auto& [label, ms] : by_label) std::printf("  %-20s %8.2f ms\n", label.c_str(), ms);
      if (std::string(std::getenv("HAPTIC_DETECTOR_PROFILE")) == "2") {
        size_t d = 0;
        for (const auto& st : vk.plan().steps) {
          if (st.type == tflite::OpType::Reshape) continue;
          const size_t n = st.type == tflite::OpType::Concatenation ? st.inputs.size() : 1;
          double us = 0;
          for (size_t j = 0; j < n && d < h.rec.timings().size(); ++j) us += h.rec.timings()[d++].us;
          std::printf("    %-18s %3dx%3dx%4d -> %3dx%3dx%4d k%d s%d %8.2f ms  %.2f GMAC/s\n", tflite::op_name(st.type),
                      st.in.h, st.in.w, st.in.c, st.out.h, st.out.w, st.out.c, st.win.kh, st.win.stride_h, us / 1000,
                      st.macs / us / 1000);
        }
      }
      h.rec.set_profiling(false);
    }
    std::printf("%s batch %d: cpu %.1f ms/image, vulkan (%s) %.1f ms/image, ratio %.2f\n",
                m.where.c_str(), batch, cpu_ms, h.gpu.ctx.info().name.c_str(), vk_ms, vk_ms / cpu_ms);
    ::testing::Test::RecordProperty(std::filesystem::path(m.where).filename().string() + "_cpu_ms",
                                    std::to_string(cpu_ms));
    ::testing::Test::RecordProperty(std::filesystem::path(m.where).filename().string() + "_vk_ms",
                                    std::to_string(vk_ms));
  }
  return worst;
}

TEST(GraphVk, HandBuiltGraphsMatchCpu) {
  for (int batch : {1, 3})
    for (auto kernel : {ops::ConvKernel::Auto, ops::ConvKernel::Tiled}) {
      compare(with_f16_constants(palm_like()), batch, 500 + batch, kernel);
      compare(with_f16_constants(landmark_like()), batch, 600 + batch, kernel);
    }
}

TEST(GraphVk, BatchIsPerImage) {
  // Image 1 of a batch of 3 recorded in one command buffer gives what it gives alone.
  const auto m = with_f16_constants(palm_like());
  VkHarness h;
  GraphVk one(m, h.dev, 1), three(m, h.dev, 3);
  const auto x = random_floats(three.input_size(), 900, 0.f, 1.f);
  three.run(x.data());
  one.run(x.data() + one.input_size());
  const auto a = one.output(0), b = three.output(0);
  const std::vector<float> va(a.begin(), a.end()), vb(b.begin() + a.size(), b.begin() + 2 * a.size());
  EXPECT_EQ(max_abs_diff(va, vb), 0.0);  // the same kernels and sums per image
  EXPECT_GT(max_abs(va), 0.0);
}

// The palm_detection_full architecture at its real size (DETECTOR.md §2: stem, 4/4/6/6/4
// depthwise layers per stage, pooled and channel-padded skips, the FPN with its two resizes,
// the four heads, RESHAPE and CONCATENATION) with random weights: the whole-graph check and
// timing where the model files are not installed.
tflite::Model palm_full_shaped() {
  Builder b;
  b.m.where = "palm_full_shaped";
  auto weights = [&](std::vector<int32_t> shape, float scale) {
    const int t = b.weights(shape);
    for (float& v : b.m.tensors[size_t(t)].f32) v *= scale;
    return t;
  };
  auto prelu = [&](int x, int h, int c) {
    const int y = b.act({1, h, h, c});
    b.op(OpType::PRelu, {x, weights({1, 1, c}, 0.25f)}, y);
    return y;
  };
  auto conv1 = [&](int x, int h, int i, int o) {
    const int y = b.act({1, h, h, o});
    b.op(OpType::Conv2D, {x, weights({o, 1, 1, i}, 1.f / std::sqrt(float(i))), weights({o}, 0.1f)}, y);
    return y;
  };
  auto dw = [&](int x, int h, int c, int s) {
    const int y = b.act({1, h / s, h / s, c});
    auto& op = b.op(OpType::DepthwiseConv2D, {x, weights({1, 5, 5, c}, 0.2f), weights({c}, 0.1f)}, y);
    op.padding = Padding::Same, op.stride_h = op.stride_w = s;
    return y;
  };
  auto add = [&](int a, int c2, int h, int c) {
    const int y = b.act({1, h, h, c});
    b.op(OpType::Add, {a, c2}, y);
    return y;
  };
  auto block = [&](int x, int h, int c) { return prelu(add(conv1(dw(x, h, c, 1), h, c, c), x, h, c), h, c); };
  auto down = [&](int x, int h, int c, int o) {
    const int main = conv1(dw(x, h, c, 2), h / 2, c, o);
    const int mp = b.act({1, h / 2, h / 2, c});
    auto& pool = b.op(OpType::MaxPool2D, {x}, mp);
    pool.padding = Padding::Same, pool.stride_h = pool.stride_w = 2, pool.filter_h = pool.filter_w = 2;
    int skip = mp;
    if (o != c) {
      skip = b.act({1, h / 2, h / 2, o});
      b.op(OpType::Pad, {mp, b.ints({4, 2}, {0, 0, 0, 0, 0, 0, 0, o - c})}, skip);
    }
    return prelu(add(main, skip, h / 2, o), h / 2, o);
  };
  const int in = b.act({1, 192, 192, 3}, "input_1");
  const int c0 = b.act({1, 96, 96, 32});
  auto& stem = b.op(OpType::Conv2D, {in, weights({32, 5, 5, 3}, 0.2f), weights({32}, 0.1f)}, c0);
  stem.padding = Padding::Same, stem.stride_h = stem.stride_w = 2;
  int x = prelu(c0, 96, 32);
  for (int k = 0; k < 4; ++k) x = block(x, 96, 32);
  x = down(x, 96, 32, 64);
  for (int k = 0; k < 3; ++k) x = block(x, 48, 64);
  x = down(x, 48, 64, 128);
  for (int k = 0; k < 5; ++k) x = block(x, 24, 128);
  const int f24 = x;
  x = down(x, 24, 128, 256);
  for (int k = 0; k < 5; ++k) x = block(x, 12, 256);
  const int f12 = x;
  x = down(x, 12, 256, 256);
  for (int k = 0; k < 3; ++k) x = block(x, 6, 256);
  auto fpn = [&](int x, int h, int c, int skip, int o) {
    const int r = b.act({1, 2 * h, 2 * h, c});
    b.op(OpType::ResizeBilinear, {x, b.ints({2}, {2 * h, 2 * h})}, r).half_pixel_centers = true;
    int y = add(prelu(conv1(r, 2 * h, c, o), 2 * h, o), skip, 2 * h, o);
    for (int k = 0; k < 2; ++k) y = block(y, 2 * h, o);
    return y;
  };
  const int p12 = fpn(x, 6, 256, f12, 256);
  const int p24 = fpn(p12, 12, 256, f24, 128);
  auto head = [&](int x, int h, int c, int o, int rows_per_cell) {
    const int y = conv1(x, h, c, o);
    const int r = b.act({1, h * h * rows_per_cell, o / rows_per_cell});
    b.op(OpType::Reshape, {y}, r);
    return r;
  };
  const int reg = b.act({1, 2016, 18}, "Identity"), cls = b.act({1, 2016, 1}, "Identity_1");
  b.op(OpType::Concatenation, {head(p24, 24, 128, 36, 2), head(p12, 12, 256, 108, 6)}, reg).axis = 1;
  b.op(OpType::Concatenation, {head(p24, 24, 128, 2, 2), head(p12, 12, 256, 6, 6)}, cls).axis = 1;
  b.m.inputs = {in};
  b.m.outputs = {reg, cls};
  return b.m;
}

TEST(GraphVk, PalmShapedGraphMatchesCpu) {
  const auto m = with_f16_constants(palm_full_shaped());
  std::printf("palm_full_shaped: %.1f M multiply-adds\n", detector::plan_graph(m, 1).macs() / 1e6);
  compare(m, 1, 700, ops::ConvKernel::Auto, true);
}

class RealModelVk : public testing::TestWithParam<const char*> {};

TEST_P(RealModelVk, MatchesCpu) {
  HAPTIC_REQUIRE_DETECTOR_MODEL(path, GetParam());
  const tflite::Model m = tflite::read_tflite(path);
  compare(m, 1, 42, ops::ConvKernel::Auto, true);
  compare(m, 2, 43, ops::ConvKernel::Auto);
}

INSTANTIATE_TEST_SUITE_P(Models, RealModelVk,
                         testing::Values("palm_detection_full.tflite", "palm_detection_lite.tflite",
                                         "hand_landmark_full.tflite", "hand_landmark_lite.tflite"),
                         [](const auto& info) {
                           std::string s = info.param;
                           return s.substr(0, s.find('.'));
                         });

}  // namespace
}  // namespace haptic::test
