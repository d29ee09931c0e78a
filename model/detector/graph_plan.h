#pragma once
// A detector graph (one of the MediaPipe Hands TFLite models) mapped once, at load, onto the
// operators of model/ref/conv_ref.h for a batch of N images: every operator's shapes resolved
// for N and checked against what the file says (shape inference against the file's shapes),
// RESHAPE turned into a view of its input's buffer, and every activation given a place in one
// float arena planned by liveness (a buffer is reused once its last reader has run).
//
// The plan knows nothing of where it runs: the CPU executor (graph_cpu.h) and the Vulkan one
// both execute its steps in order over the same arena layout.
#include "model/io/tflite.h"
#include "model/ref/conv_ref.h"

#include <cstddef>
#include <string>
#include <vector>

namespace haptic::detector {

// Offsets and sizes in the arena are in floats, each buffer starting on a multiple of this
// (256 bytes: SIMD loads, and Vulkan's largest minStorageBufferOffsetAlignment).
inline constexpr size_t kArenaAlign = 64;

struct TensorPlan {
  std::vector<int> dims;  // resolved for the batch (activations: the file's dims, batch N)
  size_t count = 0;       // elements
  bool activation = false;
  size_t offset = 0;      // activations: where the data starts in the arena
  int storage = -1;       // activations: the tensor whose buffer this one uses (itself, or the
                          // input a RESHAPE views); -1 where no step touches it
  int producer = -1;      // the step that writes it; -1 for constants and graph inputs
  std::vector<int> consumers;  // the steps that read it, in order
  bool graph_output = false;
};

// One operator of the file, resolved. Tensor indices are those of tflite::Model::tensors.
struct Step {
  int op = 0;  // index in Model::ops (for messages)
  tflite::OpType type{};
  std::vector<int> inputs;  // the activation inputs (ADD, CONCATENATION: several)
  int output = -1;
  int weights = -1, bias = -1;  // constants: CONV/DEPTHWISE filter, FC weights; PRELU alpha
                                // in `weights`; -1 where absent
  ref::Nhwc in, out;            // 4-D ops (conv, depthwise, pool, pad, resize, mean, prelu,
                                // add, logistic: the whole tensor as (N·rows, 1, 1, C))
  ref::Window win;              // conv, depthwise, max-pool (act: the fused activation)
  tflite::Activation act = tflite::Activation::None;  // ADD, FULLY_CONNECTED
  int pads[4][2] = {};          // PAD
  bool align_corners = false, half_pixel_centers = false;  // RESIZE_BILINEAR
  int fc_rows = 0, fc_in = 0, fc_out = 0;  // FULLY_CONNECTED
  size_t concat_outer = 0;                 // CONCATENATION: outer extent and each input's
  std::vector<size_t> concat_inner;        // inner extent (the axis folded in)
  bool is_view = false;                    // RESHAPE: nothing to compute, output aliases input
  long long macs = 0;                      // multiply-adds of the step (conv, dw, FC)

  // Epilogue fusion (PlanOptions::fuse; CONV_2D, DEPTHWISE_CONV_2D, FULLY_CONNECTED only):
  //   y = prelu(post_act(act(conv + bias) + residual))
  // where a following ADD (the conv's only reader) and a following PRELU (the only reader of
  // what precedes it) were folded in. The fused step takes the place of the last folded op
  // (so the residual exists when it runs); `output` is that op's output.
  int residual = -1;                                       // ADD's other input (in `inputs`)
  tflite::Activation post_act = tflite::Activation::None;  // the folded ADD's activation
  int prelu = -1;                                          // the folded PRELU's alpha
  std::vector<int> folded_ops;                             // their indices in Model::ops
};

struct PlanOptions {
  bool fuse = false;  // fold ADD / PRELU into the producing conv's epilogue (see Step)
};

struct GraphPlan {
  std::string where;  // the model file, for messages
  int batch = 1;
  std::vector<TensorPlan> tensors;  // one per Model::tensors entry
  std::vector<Step> steps;          // in execution order
  int input = -1;                   // the graph's single input tensor
  std::vector<int> outputs;         // the graph's outputs, in the file's order
  size_t arena_floats = 0;
  bool fused = false;

  const TensorPlan& tensor(int i) const { return tensors.at(size_t(i)); }
  long long macs() const;  // multiply-adds of one pass over the batch
};

// Plans `m` for `batch` images. Throws InputError naming the file (m.where), the operator's
// index and type and what was expected when an operator's inputs or outputs do not have the
// shapes the operator implies, or when the graph uses something the ops do not support.
// With opt.fuse the arena is planned for the fused steps (a folded intermediate gets no buffer).
GraphPlan plan_graph(const tflite::Model& m, int batch, PlanOptions opt = {});

// "op 12 (CONV_2D)" for messages.
std::string op_label(const tflite::Model& m, int op);

}  // namespace haptic::detector
