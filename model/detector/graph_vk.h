#pragma once
// The Vulkan backend of the detector graphs: a GraphPlan (fused: conv / depthwise + ADD +
// PRELU in one epilogue) executed step by step on the kernels of model/ops/detector_ops.h.
// Built once at load: every filter uploaded once as fp16 (the file's halves, packed two per
// uint), biases and PReLU slopes as float32, and all activations placed in one device
// allocation at the offsets the plan gives. A call records the whole batch of N images into
// one command buffer with no host round trip inside the graph; record() lets a caller put
// several graphs (a frame's palm pass and its hands' landmark passes) into the same one.
#include "model/detector/graph_plan.h"
#include "model/io/tflite.h"
#include "model/ops/detector_ops.h"
#include "model/ops/device.h"

#include <memory>
#include <span>
#include <vector>

namespace haptic::detector {

class GraphVk {
 public:
  // `dev` must outlive the graph. The model may be dropped afterwards.
  GraphVk(const tflite::Model& m, ops::Device& dev, int batch,
          ops::ConvKernel kernel = ops::ConvKernel::Auto);

  const GraphPlan& plan() const { return plan_; }
  int batch() const { return plan_.batch; }
  size_t input_size() const;  // N·H·W·C floats

  // The three parts of run(), for callers that record more than one graph per submit:
  // set_input before the recorder's begin(), record between begin() and submit(),
  // fetch_outputs after submit().
  void set_input(const float* input);
  void record();
  void fetch_outputs();

  // set_input, begin, record, submit, fetch_outputs. Outputs stay valid until the next call.
  void run(const float* input);
  int output_count() const { return int(plan_.outputs.size()); }
  std::span<const float> output(int k) const;  // graph output k (the file's order), all images
  const std::vector<int>& output_dims(int k) const;

  // The device buffer of an activation tensor (views resolved), for callers chaining graphs.
  hvk::Slice tensor_slice(int tensor) const;

 private:
  struct Consts {
    hvk::Slice w, b, alpha;  // fp16 filter / FC weights, float32 bias, float32 PReLU slopes
  };
  void record_step(const Step& s, const Consts& c);

  ops::Device& dev_;
  ops::ConvKernel kernel_;
  GraphPlan plan_;
  std::unique_ptr<hvk::Arena> arena_;  // weights and the activations' one allocation
  hvk::Slice activations_;
  std::vector<Consts> consts_;  // per step
  std::vector<std::vector<float>> outputs_;
};

}  // namespace haptic::detector
