// The detector graph plan on hand-built TFLite models shaped like the palm and landmark
// graphs (conv stem, PReLU, residual, pooled+padded skip, resize, two heads reshaped and
// concatenated; mean and fully connected): shapes resolved for a batch, the file's shapes
// checked op by op with errors naming the file and the operator, RESHAPE as a view, and an
// arena in which no two buffers alive at the same step overlap.
#include "model/detector/graph_plan.h"
#include "tests/testutil.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace haptic {
namespace {

using detector::GraphPlan;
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
    t.f32 = test::random_floats(n, m.tensors.size());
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
tflite::Model palm_like() {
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
tflite::Model landmark_like() {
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

// Every pair of buffers alive at the same step is disjoint in the arena.
void expect_disjoint_live_buffers(const GraphPlan& p) {
  const int n = int(p.steps.size());
  std::vector<int> first(p.tensors.size(), INT32_MAX), last(p.tensors.size(), -2);
  auto touch = [&](int t, int k) {
    const int s = p.tensor(t).storage;
    first[size_t(s)] = std::min(first[size_t(s)], k);
    last[size_t(s)] = std::max(last[size_t(s)], k);
  };
  touch(p.input, -1);
  for (int k = 0; k < n; ++k) {
    for (int i : p.steps[size_t(k)].inputs) touch(i, k);
    touch(p.steps[size_t(k)].output, k);
  }
  for (int o : p.outputs) touch(o, n);
  for (size_t a = 0; a < p.tensors.size(); ++a)
    for (size_t b = a + 1; b < p.tensors.size(); ++b) {
      if (last[a] < -1 || last[b] < -1) continue;
      EXPECT_EQ(p.tensors[a].storage, int(a));
      EXPECT_EQ(p.tensors[b].storage, int(b));
      const bool together = first[a] <= last[b] && first[b] <= last[a];
      if (!together) continue;
      const auto& ta = p.tensors[a];
      const auto& tb = p.tensors[b];
      const bool overlap = ta.offset < tb.offset + tb.count && tb.offset < ta.offset + ta.count;
      EXPECT_FALSE(overlap) << "tensors " << a << " and " << b << " share arena floats while both live";
      EXPECT_LE(ta.offset + ta.count, p.arena_floats);
      EXPECT_EQ(ta.offset % detector::kArenaAlign, 0u);
    }
}

TEST(GraphPlan, PalmLikeShapesForABatch) {
  const auto m = palm_like();
  const GraphPlan p = detector::plan_graph(m, 3);
  ASSERT_EQ(p.steps.size(), m.ops.size());
  EXPECT_EQ(p.tensor(p.input).dims, (std::vector<int>{3, 8, 8, 3}));
  ASSERT_EQ(p.outputs.size(), 1u);
  EXPECT_EQ(p.tensor(p.outputs[0]).dims, (std::vector<int>{3, 56, 1}));
  // The stem: 5x5 stride 2 SAME on 8 pads 1 before, out 4.
  EXPECT_EQ(p.steps[0].out, (ref::Nhwc{3, 4, 4, 4}));
  EXPECT_EQ(p.steps[0].win.kh, 5);
  EXPECT_EQ(p.steps[0].macs, 3LL * 16 * 4 * 25 * 3);
  // PRelu works on (N·rows, 1, 1, C).
  EXPECT_EQ(p.steps[1].in, (ref::Nhwc{3 * 16, 1, 1, 4}));
  EXPECT_EQ(p.steps[7].pads[3][1], 4);
  EXPECT_EQ(p.steps[8].out, (ref::Nhwc{3, 4, 4, 8}));
  EXPECT_TRUE(p.steps[8].half_pixel_centers);
  // RESHAPE views its input's buffer; CONCATENATION joins per image: 3 rows of 32 + 24.
  const auto& r1 = p.steps[10];
  EXPECT_TRUE(r1.is_view);
  EXPECT_EQ(p.tensor(r1.output).storage, r1.inputs[0]);
  EXPECT_EQ(p.tensor(r1.output).offset, p.tensor(r1.inputs[0]).offset);
  const auto& cat = p.steps.back();
  EXPECT_EQ(cat.concat_outer, 3u);
  EXPECT_EQ(cat.concat_inner, (std::vector<size_t>{32, 24}));
  // The skip of the residual is read by the ADD: its consumers are the dw conv and the add.
  EXPECT_EQ(p.tensor(m.ops[1].outputs[0]).consumers, (std::vector<int>{2, 4}));
  expect_disjoint_live_buffers(p);
  // Liveness reuses memory: the arena is smaller than all activations side by side.
  size_t all = 0;
  for (const auto& t : p.tensors)
    if (t.activation && t.storage >= 0) all += t.count;
  EXPECT_LT(p.arena_floats, all);
}

TEST(GraphPlan, FusedEpilogues) {
  const auto m = palm_like();
  const GraphPlan p = detector::plan_graph(m, 2, {.fuse = true});
  // Stem conv + PRELU, and 1x1 conv + ADD(skip) + PRELU, each become one step: 14 - 3 = 11.
  ASSERT_EQ(p.steps.size(), m.ops.size() - 3);
  EXPECT_EQ(p.steps[0].prelu, m.ops[1].inputs[1]);
  EXPECT_EQ(p.steps[0].output, m.ops[1].outputs[0]);
  EXPECT_EQ(p.steps[0].folded_ops, (std::vector<int>{1}));
  const auto& blk = p.steps[2];  // dw is step 1, the 1x1 conv step 2
  EXPECT_EQ(blk.op, 3);
  EXPECT_EQ(blk.residual, m.ops[1].outputs[0]);
  EXPECT_EQ(blk.prelu, m.ops[5].inputs[1]);
  EXPECT_EQ(blk.output, m.ops[5].outputs[0]);
  EXPECT_EQ(blk.folded_ops, (std::vector<int>{4, 5}));
  // The folded intermediates have no buffer; what remains never overlaps while alive.
  EXPECT_EQ(p.tensor(m.ops[3].outputs[0]).storage, -1);
  EXPECT_EQ(p.tensor(m.ops[4].outputs[0]).storage, -1);
  expect_disjoint_live_buffers(p);
  EXPECT_LE(p.arena_floats, detector::plan_graph(m, 2).arena_floats);
}

TEST(GraphPlan, LandmarkLikeHead) {
  const auto m = landmark_like();
  for (int n : {1, 2, 5}) {
    const GraphPlan p = detector::plan_graph(m, n);
    EXPECT_EQ(p.tensor(p.outputs[0]).dims, (std::vector<int>{n, 63}));
    EXPECT_EQ(p.tensor(p.outputs[1]).dims, (std::vector<int>{n, 1}));
    EXPECT_EQ(p.steps[2].fc_rows, n);
    EXPECT_EQ(p.steps[2].fc_in, 8);
    EXPECT_EQ(p.steps[0].win.act, Activation::Relu6);
    expect_disjoint_live_buffers(p);
  }
}

TEST(GraphPlan, WrongFileShapesNamed) {
  {
    auto m = palm_like();
    m.tensors[size_t(m.ops[0].outputs[0])].shape = {1, 5, 5, 4};  // SAME stride 2 gives 4
    const std::string e = test::error_of([&] { detector::plan_graph(m, 1); });
    EXPECT_NE(e.find("mini.tflite"), std::string::npos) << e;
    EXPECT_NE(e.find("op 0 (CONV_2D)"), std::string::npos) << e;
    EXPECT_NE(e.find("[1,4,4,4]"), std::string::npos) << e;
  }
  {
    auto m = palm_like();
    m.tensors[size_t(m.ops[0].inputs[1])].shape = {4, 5, 5, 2};  // filter channels != input
    const std::string e = test::error_of([&] { detector::plan_graph(m, 1); });
    EXPECT_NE(e.find("op 0 (CONV_2D)"), std::string::npos) << e;
    EXPECT_NE(e.find("filter"), std::string::npos) << e;
  }
  {
    auto m = palm_like();
    m.tensors[size_t(m.ops[1].inputs[1])].shape = {1, 1, 3};  // alpha per channel
    const std::string e = test::error_of([&] { detector::plan_graph(m, 1); });
    EXPECT_NE(e.find("op 1 (PRELU)"), std::string::npos) << e;
  }
  {
    auto m = palm_like();
    // The second head reshaped to (12, 2): same count, but concat needs equal non-axis dims.
    m.tensors[size_t(m.ops.back().inputs[1])].shape = {1, 12, 2};
    const std::string e = test::error_of([&] { detector::plan_graph(m, 1); });
    EXPECT_NE(e.find("mini.tflite: op 13 (CONCATENATION)"), std::string::npos) << e;
  }
  {
    auto m = palm_like();
    m.tensors[size_t(m.inputs[0])].shape = {2, 8, 8, 3};  // the file's batch must be 1
    const std::string e = test::error_of([&] { detector::plan_graph(m, 1); });
    EXPECT_NE(e.find("batch"), std::string::npos) << e;
  }
  {
    auto m = landmark_like();
    m.ops[0].inputs[0] = m.ops[1].outputs[0];  // reads a tensor computed later
    const std::string e = test::error_of([&] { detector::plan_graph(m, 1); });
    EXPECT_NE(e.find("op 0 (CONV_2D)"), std::string::npos) << e;
    EXPECT_NE(e.find("before it is computed"), std::string::npos) << e;
  }
  {
    auto m = palm_like();
    m.ops[4].inputs[1] = m.inputs[0];  // ADD of different shapes
    const std::string e = test::error_of([&] { detector::plan_graph(m, 1); });
    EXPECT_NE(e.find("op 4 (ADD)"), std::string::npos) << e;
  }
  {
    auto m = landmark_like();
    m.ops[1].inputs[1] = 0;  // MEAN axes from an activation
    const std::string e = test::error_of([&] { detector::plan_graph(m, 1); });
    EXPECT_NE(e.find("op 1 (MEAN)"), std::string::npos) << e;
  }
}

}  // namespace
}  // namespace haptic
