#pragma once
// Builds small TFLite flatbuffers for the reader's tests and the fuzz seeds: tensors, constant
// buffers and operators as a converter would write them, plus any deviation a hostile file
// might carry (each field is the caller's to set).
#include "model/io/array.h"
#include "model/io/tflite_schema_generated.h"

#include <cstring>
#include <functional>
#include <string>
#include <vector>

namespace haptic::test {

namespace tfb = haptic::tflite::fb;

class TfliteBuilder {
 public:
  struct TensorSpec {
    std::vector<int32_t> shape;
    tfb::TensorType type = tfb::TensorType::FLOAT32;
    std::vector<uint8_t> data;  // empty: an activation
    std::string name;
    bool quantized = false;
    int buffer = -1;  // -1: its own buffer (or the empty one)
  };
  struct OpSpec {
    int code = 0;
    std::vector<int> in, out;
    tfb::BuiltinOptions options_type = tfb::BuiltinOptions::NONE;
    std::function<flatbuffers::Offset<void>(flatbuffers::FlatBufferBuilder&)> options;
    bool custom_options = false;
  };

  std::vector<TensorSpec> tensors;
  std::vector<OpSpec> ops;
  std::vector<int> inputs, outputs;
  uint32_t version = 3;
  int subgraphs = 1;
  std::string custom_code;  // set: the first operator code is this custom operator

  int activation(std::vector<int32_t> shape, std::string name = "") {
    tensors.push_back({std::move(shape), tfb::TensorType::FLOAT32, {}, std::move(name)});
    return int(tensors.size()) - 1;
  }
  int const_f16(std::vector<int32_t> shape, const std::vector<float>& v, std::string name = "") {
    std::vector<uint8_t> d(v.size() * 2);
    for (size_t i = 0; i < v.size(); ++i) {
      uint16_t h = float_to_half(v[i]);
      std::memcpy(&d[2 * i], &h, 2);
    }
    tensors.push_back({std::move(shape), tfb::TensorType::FLOAT16, std::move(d), std::move(name)});
    return int(tensors.size()) - 1;
  }
  int const_f32(std::vector<int32_t> shape, const std::vector<float>& v, std::string name = "") {
    std::vector<uint8_t> d(v.size() * 4);
    std::memcpy(d.data(), v.data(), d.size());
    tensors.push_back({std::move(shape), tfb::TensorType::FLOAT32, std::move(d), std::move(name)});
    return int(tensors.size()) - 1;
  }
  int const_i32(std::vector<int32_t> shape, const std::vector<int32_t>& v, std::string name = "") {
    std::vector<uint8_t> d(v.size() * 4);
    std::memcpy(d.data(), v.data(), d.size());
    tensors.push_back({std::move(shape), tfb::TensorType::INT32, std::move(d), std::move(name)});
    return int(tensors.size()) - 1;
  }
  // A float16 weight behind its DEQUANTIZE, as the MLIR converter writes it; returns the
  // float32 tensor the operators read.
  int weight(std::vector<int32_t> shape, const std::vector<float>& v, std::string name = "w") {
    const int h = const_f16(shape, v, name + "_f16");
    const int f = activation(shape, name);
    ops.push_back({6, {h}, {f}});
    return f;
  }
  OpSpec& op(int code, std::vector<int> in, std::vector<int> out) {
    ops.push_back({code, std::move(in), std::move(out)});
    return ops.back();
  }

  std::vector<uint8_t> finish() const {
    flatbuffers::FlatBufferBuilder b;
    // Operator codes in order of first use; buffer 0 is the empty sentinel.
    std::vector<int> codes;
    for (const OpSpec& o : ops)
      if (std::find(codes.begin(), codes.end(), o.code) == codes.end()) codes.push_back(o.code);
    std::vector<flatbuffers::Offset<tfb::OperatorCode>> code_offs;
    for (size_t i = 0; i < codes.size(); ++i) {
      const int c = codes[i];
      if (i == 0 && !custom_code.empty())
        code_offs.push_back(tfb::CreateOperatorCodeDirect(b, 32, custom_code.c_str(), 1, 32));
      else
        code_offs.push_back(tfb::CreateOperatorCode(b, int8_t(std::min(c, 127)), 0, 1, c));
    }
    std::vector<flatbuffers::Offset<tfb::Buffer>> bufs{tfb::CreateBuffer(b)};
    std::vector<flatbuffers::Offset<tfb::Tensor>> ts;
    for (const TensorSpec& t : tensors) {
      uint32_t buf = 0;
      if (t.buffer >= 0) {
        buf = uint32_t(t.buffer);
      } else if (!t.data.empty()) {
        b.ForceVectorAlignment(t.data.size(), 1, 16);
        bufs.push_back(tfb::CreateBufferDirect(b, &t.data));
        buf = uint32_t(bufs.size() - 1);
      }
      // Float tensors carry an empty table, as the MLIR converter writes them.
      std::vector<float> scale{0.5f};
      auto q = tfb::CreateQuantizationParametersDirect(b, nullptr, nullptr,
                                                        t.quantized ? &scale : nullptr);
      ts.push_back(tfb::CreateTensorDirect(b, &t.shape, t.type, buf, t.name.c_str(), q));
    }
    std::vector<flatbuffers::Offset<tfb::Operator>> os;
    for (const OpSpec& o : ops) {
      const auto idx = uint32_t(std::find(codes.begin(), codes.end(), o.code) - codes.begin());
      auto opts = o.options ? o.options(b) : flatbuffers::Offset<void>();
      std::vector<uint8_t> custom{1, 2, 3};
      os.push_back(tfb::CreateOperatorDirect(b, idx, &o.in, &o.out, o.options_type, opts,
                                             o.custom_options ? &custom : nullptr));
    }
    std::vector<flatbuffers::Offset<tfb::SubGraph>> gs;
    for (int g = 0; g < subgraphs; ++g)
      gs.push_back(tfb::CreateSubGraphDirect(b, &ts, &inputs, &outputs, &os, "main"));
    auto m = tfb::CreateModelDirect(b, version, &code_offs, &gs, "test model", &bufs);
    tfb::FinishModelBuffer(b, m);
    return {b.GetBufferPointer(), b.GetBufferPointer() + b.GetSize()};
  }
};

// Options tables of the operators the tests use.
inline std::function<flatbuffers::Offset<void>(flatbuffers::FlatBufferBuilder&)> conv_options(
    tfb::Padding p, int stride, tfb::ActivationFunctionType act = tfb::ActivationFunctionType::NONE,
    int dilation = 1) {
  return [=](flatbuffers::FlatBufferBuilder& b) {
    return tfb::CreateConv2DOptions(b, p, stride, stride, act, dilation, dilation).Union();
  };
}

// A small graph of the detector's kind: a float16 3×3 convolution (stride 2, SAME, RELU6) with
// a float32 bias, a PReLU with a float16 alpha and a reshape to (1, 8).
inline TfliteBuilder tiny_conv_model() {
  TfliteBuilder m;
  const int x = m.activation({1, 4, 4, 3}, "input_1");
  std::vector<float> w(2 * 3 * 3 * 3);
  for (size_t i = 0; i < w.size(); ++i) w[i] = 0.125f * float(int(i % 7) - 3);
  const int wf = m.weight({2, 3, 3, 3}, w, "conv_w");
  const int bias = m.const_f32({2}, {0.5f, -0.25f}, "conv_b");
  const int c = m.activation({1, 2, 2, 2}, "conv");
  m.op(3, {x, wf, bias}, {c}).options_type = tfb::BuiltinOptions::Conv2DOptions;
  m.ops.back().options = conv_options(tfb::Padding::SAME, 2, tfb::ActivationFunctionType::RELU6);
  const int alpha = m.weight({1, 1, 2}, {0.25f, 0.5f}, "alpha");
  const int p = m.activation({1, 2, 2, 2}, "prelu");
  m.op(54, {c, alpha}, {p});
  const int shape = m.const_i32({2}, {1, 8}, "shape");
  const int y = m.activation({1, 8}, "Identity");
  auto& r = m.op(22, {p, shape}, {y});
  r.options_type = tfb::BuiltinOptions::ReshapeOptions;
  r.options = [](flatbuffers::FlatBufferBuilder& b) {
    std::vector<int32_t> s{1, 8};
    return tfb::CreateReshapeOptionsDirect(b, &s).Union();
  };
  m.inputs = {x};
  m.outputs = {y};
  return m;
}

// Every other operator of the detector graphs once, with its options: depthwise (VALID, s1),
// max-pool, channel PAD, RESIZE_BILINEAR with half-pixel centres, ADD with RELU, MEAN,
// FULLY_CONNECTED, LOGISTIC and CONCATENATION.
inline TfliteBuilder all_ops_model() {
  TfliteBuilder m;
  const int x = m.activation({1, 4, 4, 2}, "input_1");
  const int dw_w = m.weight({1, 3, 3, 2}, std::vector<float>(18, 0.5f), "dw_w");
  const int dw_b = m.weight({2}, {0.f, 1.f}, "dw_b");
  const int dw = m.activation({1, 2, 2, 2}, "dw");
  auto& d = m.op(4, {x, dw_w, dw_b}, {dw});
  d.options_type = tfb::BuiltinOptions::DepthwiseConv2DOptions;
  d.options = [](flatbuffers::FlatBufferBuilder& b) {
    return tfb::CreateDepthwiseConv2DOptions(b, tfb::Padding::VALID, 1, 1, 1).Union();
  };
  const int mp = m.activation({1, 1, 1, 2}, "pool");
  auto& p = m.op(17, {dw}, {mp});
  p.options_type = tfb::BuiltinOptions::Pool2DOptions;
  p.options = [](flatbuffers::FlatBufferBuilder& b) {
    return tfb::CreatePool2DOptions(b, tfb::Padding::SAME, 2, 2, 2, 2).Union();
  };
  const int pads = m.const_i32({4, 2}, {0, 0, 0, 0, 0, 0, 0, 2}, "pads");
  const int pd = m.activation({1, 1, 1, 4}, "pad");
  m.op(34, {mp, pads}, {pd}).options_type = tfb::BuiltinOptions::PadOptions;
  m.ops.back().options = [](flatbuffers::FlatBufferBuilder& b) { return tfb::CreatePadOptions(b).Union(); };
  const int size = m.const_i32({2}, {2, 2}, "size");
  const int rs = m.activation({1, 2, 2, 4}, "resize");
  auto& r = m.op(23, {pd, size}, {rs});
  r.options_type = tfb::BuiltinOptions::ResizeBilinearOptions;
  r.options = [](flatbuffers::FlatBufferBuilder& b) {
    return tfb::CreateResizeBilinearOptions(b, false, true).Union();
  };
  const int ad = m.activation({1, 2, 2, 4}, "add");
  auto& a = m.op(0, {rs, rs}, {ad});
  a.options_type = tfb::BuiltinOptions::AddOptions;
  a.options = [](flatbuffers::FlatBufferBuilder& b) {
    return tfb::CreateAddOptions(b, tfb::ActivationFunctionType::RELU).Union();
  };
  const int axes = m.const_i32({2}, {1, 2}, "axes");
  const int mn = m.activation({1, 4}, "mean");
  auto& me = m.op(40, {ad, axes}, {mn});
  me.options_type = tfb::BuiltinOptions::ReducerOptions;
  me.options = [](flatbuffers::FlatBufferBuilder& b) { return tfb::CreateReducerOptions(b, false).Union(); };
  const int fw = m.weight({3, 4}, std::vector<float>(12, 0.25f), "fc_w");
  const int fb_ = m.weight({3}, {1.f, 2.f, 3.f}, "fc_b");
  const int fc = m.activation({1, 3}, "fc");
  auto& f = m.op(9, {mn, fw, fb_}, {fc});
  f.options_type = tfb::BuiltinOptions::FullyConnectedOptions;
  f.options = [](flatbuffers::FlatBufferBuilder& b) {
    return tfb::CreateFullyConnectedOptions(b).Union();
  };
  const int lg = m.activation({1, 3}, "Identity_1");
  m.op(14, {fc}, {lg});
  const int cat = m.activation({1, 6}, "Identity");
  auto& c = m.op(2, {fc, lg}, {cat});
  c.options_type = tfb::BuiltinOptions::ConcatenationOptions;
  c.options = [](flatbuffers::FlatBufferBuilder& b) {
    return tfb::CreateConcatenationOptions(b, 1).Union();
  };
  m.inputs = {x};
  m.outputs = {cat, lg};
  return m;
}

}  // namespace haptic::test
