// The detector graph plan on hand-built TFLite models shaped like the palm and landmark
// graphs (conv stem, PReLU, residual, pooled+padded skip, resize, two heads reshaped and
// concatenated; mean and fully connected): shapes resolved for a batch, the file's shapes
// checked op by op with errors naming the file and the operator, RESHAPE as a view, and an
// arena in which no two buffers alive at the same step overlap.
#include "model/detector/graph_plan.h"
#include "tests/detector_testgraphs.h"
#include "tests/testutil.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace haptic {
namespace {

using detector::GraphPlan;
using test::landmark_like;
using test::palm_like;
using tflite::Activation;
using tflite::OpType;
using tflite::Padding;
using tflite::Tensor;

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
    auto m = palm_like();  // an input too large for any batch (2^31 elements)
    m.tensors[size_t(m.inputs[0])].shape = {1, 32768, 32768, 2};
    const std::string e = test::error_of([&] { detector::plan_graph(m, 1); });
    EXPECT_NE(e.find("2^30"), std::string::npos) << e;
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
