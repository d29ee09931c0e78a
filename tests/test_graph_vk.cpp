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
// CPU path's fast executor with OMP_NUM_THREADS) are informational.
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
#include <string>

namespace haptic::test {
namespace {

using detector::CpuPath;
using detector::GraphCpu;
using detector::GraphVk;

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

std::string model_path(const std::string& file) {
  const char* env = std::getenv("HAPTIC_MODELS");
  return (std::filesystem::path(env && *env ? env : "/work/models") / file).string();
}

class RealModelVk : public testing::TestWithParam<const char*> {};

TEST_P(RealModelVk, MatchesCpu) {
  const std::string path = model_path(GetParam());
  if (!std::filesystem::exists(path)) {
    const char* ci = std::getenv("CI");
    if (ci && std::string(ci) == "true")
      FAIL() << path << " is missing (tools/fetch_models.sh fetches the models)";
    GTEST_SKIP() << path << " is missing (tools/fetch_models.sh fetches the models)";
  }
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
