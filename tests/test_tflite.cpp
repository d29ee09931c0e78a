// The TFLite reader: the four MediaPipe Hands models as DETECTOR.md measured them (operator
// counts, inputs, outputs, float16 weights), small built models read back field by field, and
// hostile files refused with an InputError that names the file and what is wrong.
#include "model/io/detector_models.h"
#include "model/io/tflite.h"
#include "tests/testutil.h"
#include "tests/tflite_builder.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>

namespace haptic::test {
namespace {

using tflite::OpType;
namespace fs = std::filesystem;

// The folder the program itself reads the models from (model/io/detector_models.h).
fs::path models_dir() { return detector_models_dir(); }

// The models come from `haptic models fetch` (setup.sh runs it). Locally a missing file skips
// with the command to run; in CI it fails.
#define REQUIRE_MODEL(path)                                                                 \
  if (!fs::exists(path)) {                                                                  \
    if (std::getenv("CI")) FAIL() << path << " is missing: haptic models fetch";          \
    GTEST_SKIP() << path << " is missing: run haptic models fetch";                       \
  }

std::map<OpType, int> count_ops(const tflite::Model& m) {
  std::map<OpType, int> n;
  for (const auto& o : m.ops) ++n[o.type];
  return n;
}

struct RealModel {
  const char* file;
  size_t ops;  // after DEQUANTIZE folding (DETECTOR.md §2, "non-DEQUANTIZE ops")
  int conv, dw, add;
  std::vector<int32_t> input;
  std::vector<std::pair<const char*, std::vector<int32_t>>> outputs;
};

class RealModels : public testing::TestWithParam<RealModel> {};

TEST_P(RealModels, ReadAsStudied) {
  const RealModel& r = GetParam();
  const fs::path path = models_dir() / r.file;
  REQUIRE_MODEL(path);
  const tflite::Model m = tflite::read_tflite(path.string());
  EXPECT_EQ(m.description, "MLIR Converted.");
  EXPECT_EQ(m.ops.size(), r.ops);
  auto n = count_ops(m);
  EXPECT_EQ(n[OpType::Conv2D], r.conv);
  EXPECT_EQ(n[OpType::DepthwiseConv2D], r.dw);
  EXPECT_EQ(n[OpType::Add], r.add);
  ASSERT_EQ(m.inputs.size(), 1u);
  EXPECT_EQ(m.tensor(m.input_index("input_1")).shape, r.input);
  ASSERT_EQ(m.outputs.size(), r.outputs.size());
  for (const auto& [name, shape] : r.outputs) EXPECT_EQ(m.tensor(m.output_index(name)).shape, shape) << name;
  // Every weight a convolution reads is a float16 constant (its DEQUANTIZE folded), and the
  // activations between operators are float32 without data.
  int64_t params = 0;
  for (const auto& o : m.ops) {
    if (o.type != OpType::Conv2D && o.type != OpType::DepthwiseConv2D) continue;
    const auto& w = m.tensor(o.inputs[1]);
    EXPECT_EQ(w.kind, tflite::Tensor::Kind::ConstF16) << w.name;
    EXPECT_EQ(int64_t(w.f16.size()), w.numel());
    params += w.numel();
    EXPECT_FALSE(m.tensor(o.inputs[0]).is_const());
    EXPECT_FALSE(m.tensor(o.outputs[0]).is_const());
  }
  EXPECT_GT(params, 500'000);
  EXPECT_THROW(m.output_index("nope"), InputError);
}

INSTANTIATE_TEST_SUITE_P(
    Detector, RealModels,
    testing::Values(
        RealModel{"palm_detection_full.tflite", 139, 35, 28, 30, {1, 192, 192, 3},
                  {{"Identity", {1, 2016, 18}}, {"Identity_1", {1, 2016, 1}}}},
        RealModel{"palm_detection_lite.tflite", 119, 30, 23, 25, {1, 192, 192, 3},
                  {{"Identity", {1, 2016, 18}}, {"Identity_1", {1, 2016, 1}}}},
        RealModel{"hand_landmark_full.tflite", 63, 31, 16, 9, {1, 224, 224, 3},
                  {{"Identity", {1, 63}}, {"Identity_1", {1, 1}}, {"Identity_2", {1, 1}},
                   {"Identity_3", {1, 63}}}},
        RealModel{"hand_landmark_lite.tflite", 65, 31, 16, 10, {1, 224, 224, 3},
                  {{"Identity", {1, 63}}, {"Identity_1", {1, 1}}, {"Identity_2", {1, 1}},
                   {"Identity_3", {1, 63}}}}),
    [](const auto& info) {
      std::string s = info.param.file;
      return s.substr(0, s.find('.'));
    });

tflite::Model parse(const std::vector<uint8_t>& b, const std::string& where = "t.tflite") {
  return tflite::parse_tflite(b.data(), b.size(), where);
}

TEST(Tflite, BuiltModelReadsBack) {
  const tflite::Model m = parse(tiny_conv_model().finish());
  EXPECT_EQ(m.description, "test model");
  ASSERT_EQ(m.ops.size(), 3u);  // the two DEQUANTIZEs folded
  const auto& conv = m.ops[0];
  EXPECT_EQ(conv.type, OpType::Conv2D);
  EXPECT_EQ(conv.padding, tflite::Padding::Same);
  EXPECT_EQ(conv.stride_h, 2);
  EXPECT_EQ(conv.activation, tflite::Activation::Relu6);
  const auto& w = m.tensor(conv.inputs[1]);
  EXPECT_EQ(w.name, "conv_w");
  EXPECT_EQ(w.kind, tflite::Tensor::Kind::ConstF16);
  EXPECT_EQ(w.shape, (std::vector<int32_t>{2, 3, 3, 3}));
  std::vector<float> v = w.values_f32();
  for (size_t i = 0; i < v.size(); ++i) EXPECT_EQ(v[i], 0.125f * float(int(i % 7) - 3));
  EXPECT_EQ(m.tensor(conv.inputs[2]).f32, (std::vector<float>{0.5f, -0.25f}));
  EXPECT_EQ(m.ops[1].type, OpType::PRelu);
  EXPECT_EQ(m.tensor(m.ops[1].inputs[1]).values_f32(), (std::vector<float>{0.25f, 0.5f}));
  EXPECT_EQ(m.ops[2].type, OpType::Reshape);
  EXPECT_EQ(m.tensor(m.ops[2].inputs[1]).i32, (std::vector<int32_t>{1, 8}));
  EXPECT_EQ(m.tensor(m.outputs[0]).name, "Identity");
}

// Each hostile variant of the tiny model must be refused with a message that names the file
// and says what is wrong.
struct Hostile {
  const char* name;
  std::function<void(TfliteBuilder&)> spoil;
  const char* says;
};

class HostileTflite : public testing::TestWithParam<Hostile> {};

TEST_P(HostileTflite, RefusedWithReason) {
  TfliteBuilder m = tiny_conv_model();
  GetParam().spoil(m);
  const std::string e = error_of([&] { parse(m.finish(), "hostile.tflite"); });
  EXPECT_NE(e.find("hostile.tflite: "), std::string::npos) << e;
  EXPECT_NE(e.find(GetParam().says), std::string::npos) << e;
}

INSTANTIATE_TEST_SUITE_P(
    Cases, HostileTflite,
    testing::Values(
        Hostile{"version2", [](TfliteBuilder& m) { m.version = 2; }, "schema version 2"},
        Hostile{"two_subgraphs", [](TfliteBuilder& m) { m.subgraphs = 2; }, "2 subgraphs"},
        Hostile{"custom_op", [](TfliteBuilder& m) { m.custom_code = "Convolution2DTransposeBias"; },
                "custom operator 'Convolution2DTransposeBias'"},
        Hostile{"softmax", [](TfliteBuilder& m) { m.ops[2].code = 25; }, "builtin operator 25"},
        Hostile{"tensor_index",
                [](TfliteBuilder& m) { m.ops[1].in[0] = 999; }, "refers to tensor 999"},
        Hostile{"negative_index", [](TfliteBuilder& m) { m.ops[1].in[0] = -5; },
                "refers to tensor -5"},
        Hostile{"zero_dim", [](TfliteBuilder& m) { m.tensors[0].shape[1] = 0; }, "dimension 0"},
        Hostile{"huge_numel",
                [](TfliteBuilder& m) { m.tensors[0].shape = {1 << 20, 1 << 20, 1, 1}; },
                "more than 2^28 elements"},
        Hostile{"short_buffer", [](TfliteBuilder& m) { m.tensors[1].data.resize(10); },
                "has 10 bytes of data"},
        Hostile{"quantized", [](TfliteBuilder& m) { m.tensors[2].quantized = true; }, "quantized"},
        Hostile{"int8", [](TfliteBuilder& m) { m.tensors[0].type = tfb::TensorType::INT8; },
                "has type INT8"},
        Hostile{"buffer_index", [](TfliteBuilder& m) { m.tensors[1].buffer = 77; },
                "refers to buffer 77"},
        Hostile{"dilated",
                [](TfliteBuilder& m) {
                  m.ops[1].options = conv_options(tfb::Padding::SAME, 2,
                                                  tfb::ActivationFunctionType::NONE, 2);
                },
                "dilated"},
        Hostile{"tanh",
                [](TfliteBuilder& m) {
                  m.ops[1].options = conv_options(tfb::Padding::SAME, 2,
                                                  tfb::ActivationFunctionType::TANH);
                },
                "fused activation other than"},
        Hostile{"stride0",
                [](TfliteBuilder& m) { m.ops[1].options = conv_options(tfb::Padding::SAME, 0); },
                "stride_h 0"},
        Hostile{"no_options",
                [](TfliteBuilder& m) {
                  m.ops[1].options_type = tfb::BuiltinOptions::NONE;
                  m.ops[1].options = nullptr;
                },
                "lacks its options"},
        Hostile{"options_type_without_table", [](TfliteBuilder& m) { m.ops[1].options = nullptr; },
                "options table that is absent"},
        Hostile{"custom_options", [](TfliteBuilder& m) { m.ops[1].custom_options = true; },
                "custom or second-union options"},
        Hostile{"read_before_write",
                [](TfliteBuilder& m) { std::swap(m.ops[1], m.ops[3]); }, "before any operator writes it"},
        Hostile{"written_twice",
                [](TfliteBuilder& m) { m.ops.back().out[0] = m.ops[1].out[0]; },
                "already written"},
        Hostile{"f16_into_conv",
                [](TfliteBuilder& m) { m.ops[1].in[1] = 1; }, "only DEQUANTIZE may read FLOAT16"},
        Hostile{"dequantize_f32",
                [](TfliteBuilder& m) { m.ops[0].in[0] = 3; }, "not a FLOAT16 constant"},
        Hostile{"input_is_const", [](TfliteBuilder& m) { m.inputs = {3}; }, "is a constant"},
        Hostile{"output_never_computed",
                [](TfliteBuilder& m) { m.outputs = {m.activation({1, 3}, "orphan")}; },
                "never computed"},
        Hostile{"conv_inputs", [](TfliteBuilder& m) { m.ops[1].in.pop_back(); },
                "has 2 inputs and 1 outputs"}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(Tflite, EveryOperatorsOptions) {
  const tflite::Model m = parse(all_ops_model().finish());
  ASSERT_EQ(m.ops.size(), 9u);
  std::vector<OpType> types;
  for (const auto& o : m.ops) types.push_back(o.type);
  EXPECT_EQ(types, (std::vector<OpType>{OpType::DepthwiseConv2D, OpType::MaxPool2D, OpType::Pad,
                                        OpType::ResizeBilinear, OpType::Add, OpType::Mean,
                                        OpType::FullyConnected, OpType::Logistic,
                                        OpType::Concatenation}));
  EXPECT_EQ(m.ops[0].padding, tflite::Padding::Valid);
  EXPECT_EQ(m.ops[0].depth_multiplier, 1);
  EXPECT_EQ(m.ops[1].padding, tflite::Padding::Same);
  EXPECT_EQ(m.ops[1].filter_h, 2);
  EXPECT_EQ(m.ops[1].stride_w, 2);
  EXPECT_EQ(m.tensor(m.ops[2].inputs[1]).i32, (std::vector<int32_t>{0, 0, 0, 0, 0, 0, 0, 2}));
  EXPECT_TRUE(m.ops[3].half_pixel_centers);
  EXPECT_FALSE(m.ops[3].align_corners);
  EXPECT_EQ(m.ops[4].activation, tflite::Activation::Relu);
  EXPECT_FALSE(m.ops[5].keep_dims);
  EXPECT_EQ(m.ops[8].axis, 1);
  EXPECT_EQ(m.output_index("Identity_1"), m.ops[7].outputs[0]);
}

// Writes the fuzz seeds (tests/fuzz/corpus/tflite/): run by hand with
//   HAPTIC_WRITE_SEEDS=tests/fuzz/corpus/tflite build/tests/test_tflite \
//     --gtest_also_run_disabled_tests --gtest_filter='*WriteSeeds'
TEST(Tflite, DISABLED_WriteSeeds) {
  const char* dir = std::getenv("HAPTIC_WRITE_SEEDS");
  ASSERT_TRUE(dir);
  fs::create_directories(dir);
  auto put = [&](const char* name, const std::vector<uint8_t>& b) {
    std::ofstream(fs::path(dir) / name, std::ios::binary)
        .write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
  };
  put("conv_prelu_reshape.bin", tiny_conv_model().finish());
  put("all_ops.bin", all_ops_model().finish());
}

TEST(Tflite, NotAFlatbuffer) {
  std::vector<uint8_t> b = tiny_conv_model().finish();
  EXPECT_NE(error_of([&] { parse({}, "empty.tflite"); }).find("empty.tflite: is 0 bytes"),
            std::string::npos);
  std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', 0, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_NE(error_of([&] { parse(png); }).find("no 'TFL3' identifier"), std::string::npos);
  // Every truncation keeps the identifier but loses the tables' ends: the verifier catches it.
  for (size_t n = 8; n < b.size(); n += 7) {
    std::vector<uint8_t> cut(b.begin(), b.begin() + n);
    EXPECT_THROW(parse(cut), InputError) << n;
  }
  // A root offset past the end.
  std::vector<uint8_t> bad = b;
  bad[0] = 0xff, bad[1] = 0xff, bad[2] = 0xff, bad[3] = 0x7f;
  EXPECT_NE(error_of([&] { parse(bad); }).find("damaged"), std::string::npos);
}

TEST(Tflite, MissingFileNamesIt) {
  const std::string e = error_of([] { tflite::read_tflite("/nonexistent/palm.tflite"); });
  EXPECT_NE(e.find("/nonexistent/palm.tflite: cannot open"), std::string::npos) << e;
}

// Random byte damage to a valid model is read or refused with an InputError, never anything
// else (the libFuzzer target tests/fuzz/fuzz_tflite.cpp does this under the sanitizers).
TEST(Tflite, ByteDamageIsReadOrRefused) {
  const std::vector<uint8_t> good = tiny_conv_model().finish();
  std::mt19937 rng(20261217);
  int refused = 0;
  for (int i = 0; i < 3000; ++i) {
    std::vector<uint8_t> b = good;
    const int flips = 1 + int(rng() % 4);
    for (int k = 0; k < flips; ++k) b[rng() % b.size()] = uint8_t(rng());
    try {
      parse(b);
    } catch (const InputError&) {
      ++refused;
    }
  }
  EXPECT_GT(refused, 100);
}

}  // namespace
}  // namespace haptic::test
