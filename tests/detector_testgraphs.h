#pragma once
// Hand-built TFLite models (tflite::Model in memory) shaped like the detector graphs, for the
// plan and CPU executor tests: a palm-like graph (conv stem, PReLU, residual block, pooled and
// channel-padded skip, resize, two heads reshaped and concatenated) and a landmark-like head
// (ReLU6 conv, mean, two fully connected outputs, one through a logistic), plus single-op
// graphs for the fast kernels on real shapes.
#include "model/io/tflite.h"
#include "tests/testutil.h"

#include <string>
#include <vector>

namespace haptic::test {

using tflite::Activation;
using tflite::OpType;
using tflite::Padding;
using tflite::Tensor;

// A small builder for models in memory.
struct Builder {
  tflite::Model m;
  Builder() { m.where = "mini.tflite"; }
  int act(std::vector<int32_t> shape, const std::string& name = "") {
    Tensor t;
    t.name = name.empty() ? "t" + std::to_string(m.tensors.size()) : name;
    t.shape = std::move(shape);
    m.tensors.push_back(t);
    return int(m.tensors.size()) - 1;
  }
  int weights(std::vector<int32_t> shape) {
    Tensor t;
    t.name = "w" + std::to_string(m.tensors.size());
    t.shape = shape;
    t.kind = Tensor::Kind::ConstF32;
    size_t n = 1;
    for (int v : shape) n *= size_t(v);
    t.f32 = random_floats(n, m.tensors.size());
    m.tensors.push_back(t);
    return int(m.tensors.size()) - 1;
  }
  int ints(std::vector<int32_t> shape, std::vector<int32_t> v) {
    Tensor t;
    t.name = "i" + std::to_string(m.tensors.size());
    t.shape = std::move(shape);
    t.kind = Tensor::Kind::ConstI32;
    t.i32 = std::move(v);
    m.tensors.push_back(t);
    return int(m.tensors.size()) - 1;
  }
  tflite::Op& op(OpType type, std::vector<int> in, int out) {
    tflite::Op o;
    o.type = type;
    o.inputs = std::move(in);
    o.outputs = {out};
    m.ops.push_back(o);
    return m.ops.back();
  }
};

// A palm-like graph: 8x8x3 input, two heads of 32 and 24 rows concatenated.
inline tflite::Model palm_like() {
  Builder b;
  const int x = b.act({1, 8, 8, 3}, "input_1");
  const int c0 = b.act({1, 4, 4, 4});
  auto& stem = b.op(OpType::Conv2D, {x, b.weights({4, 5, 5, 3}), b.weights({4})}, c0);
  stem.padding = Padding::Same, stem.stride_h = stem.stride_w = 2;
  const int p0 = b.act({1, 4, 4, 4});
  b.op(OpType::PRelu, {c0, b.weights({1, 1, 4})}, p0);
  const int d0 = b.act({1, 4, 4, 4});
  b.op(OpType::DepthwiseConv2D, {p0, b.weights({1, 5, 5, 4}), b.weights({4})}, d0).padding = Padding::Same;
  const int c1 = b.act({1, 4, 4, 4});
  b.op(OpType::Conv2D, {d0, b.weights({4, 1, 1, 4}), b.weights({4})}, c1);
  const int a0 = b.act({1, 4, 4, 4});
  b.op(OpType::Add, {c1, p0}, a0);
  const int p1 = b.act({1, 4, 4, 4});
  b.op(OpType::PRelu, {a0, b.weights({1, 1, 4})}, p1);
  const int mp = b.act({1, 2, 2, 4});
  auto& pool = b.op(OpType::MaxPool2D, {p1}, mp);
  pool.padding = Padding::Same, pool.stride_h = pool.stride_w = 2, pool.filter_h = pool.filter_w = 2;
  const int pd = b.act({1, 2, 2, 8});
  b.op(OpType::Pad, {mp, b.ints({4, 2}, {0, 0, 0, 0, 0, 0, 0, 4})}, pd);
  const int rs = b.act({1, 4, 4, 8});
  b.op(OpType::ResizeBilinear, {pd, b.ints({2}, {4, 4})}, rs).half_pixel_centers = true;
  const int h1 = b.act({1, 4, 4, 2});
  b.op(OpType::Conv2D, {rs, b.weights({2, 1, 1, 8}), b.weights({2})}, h1);
  const int r1 = b.act({1, 32, 1});
  b.op(OpType::Reshape, {h1, b.ints({3}, {1, -1, 1})}, r1);
  const int h2 = b.act({1, 2, 2, 6});
  b.op(OpType::Conv2D, {pd, b.weights({6, 1, 1, 8}), b.weights({6})}, h2);
  const int r2 = b.act({1, 24, 1});
  b.op(OpType::Reshape, {h2}, r2);
  const int out = b.act({1, 56, 1}, "Identity_1");
  b.op(OpType::Concatenation, {r1, r2}, out).axis = 1;
  b.m.inputs = {x};
  b.m.outputs = {out};
  return b.m;
}

// A landmark-like head: conv, mean, two fully connected outputs, one through a logistic.
inline tflite::Model landmark_like() {
  Builder b;
  const int x = b.act({1, 7, 7, 3}, "input_1");
  const int c0 = b.act({1, 4, 4, 8});
  auto& stem = b.op(OpType::Conv2D, {x, b.weights({8, 3, 3, 3}), b.weights({8})}, c0);
  stem.padding = Padding::Same, stem.stride_h = stem.stride_w = 2, stem.activation = Activation::Relu6;
  const int mn = b.act({1, 8});
  b.op(OpType::Mean, {c0, b.ints({2}, {1, 2})}, mn);
  const int f1 = b.act({1, 63}, "Identity");
  b.op(OpType::FullyConnected, {mn, b.weights({63, 8}), b.weights({63})}, f1);
  const int f2 = b.act({1, 1});
  b.op(OpType::FullyConnected, {mn, b.weights({1, 8}), b.weights({1})}, f2);
  const int lg = b.act({1, 1}, "Identity_1");
  b.op(OpType::Logistic, {f2}, lg);
  b.m.inputs = {x};
  b.m.outputs = {f1, lg};
  return b.m;
}

}  // namespace haptic::test
