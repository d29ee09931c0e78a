#pragma once
// The CPU backend of the detector graphs: a GraphPlan executed step by step over its arena.
// Two paths over the same plan semantics:
//   Plain  the unfused plan, each step by the plain operators of model/ref/conv_ref.h (the
//          twin the fast path and the Vulkan kernels are tested against);
//   Fast   the fused plan: 1x1 convolutions as one matrix product over all pixels with the
//          epilogue (bias / activation / residual ADD / PReLU) on the registers
//          (gemm_epilogue.h), other full convolutions as the same product on implicitly
//          im2col'd patches, depthwise convolutions register-blocked along channels
//          (depthwise_cpu.h); on the detector's thread pool (cpu_pool.h, OMP_NUM_THREADS
//          threads) whole images per thread when there are enough (a frame's hands), else
//          each operator's rows split.
// Weights are widened from fp16 once, at construction; the model may be dropped afterwards.
#include "model/detector/gemm_epilogue.h"
#include "model/detector/graph_plan.h"
#include "model/io/tflite.h"

#include <span>
#include <vector>

namespace haptic::detector {

enum class CpuPath { Plain, Fast };

class GraphCpu {
 public:
  GraphCpu(const tflite::Model& m, int batch, CpuPath path = CpuPath::Fast);

  const GraphPlan& plan() const { return plan_; }
  int batch() const { return plan_.batch; }
  CpuPath path() const { return path_; }
  // Elements of the graph input for the whole batch (N·H·W·C, NHWC).
  size_t input_size() const;

  // Runs the graph on the first `images` (1 ≤ images ≤ batch(); -1: all) images of `input`
  // (images · input_size() / batch() floats): the plan's buffers serve any smaller batch, as
  // every operator works image by image. Outputs stay valid until the next run. With
  // step_ms, each step's wall time in ms is stored there (plan().steps order).
  void run(const float* input, int images = -1, std::vector<double>* step_ms = nullptr);
  int output_count() const { return int(plan_.outputs.size()); }
  // Graph output k (the file's order) of the last run's images: dims with the images first.
  std::span<const float> output(int k) const;
  std::vector<int> output_dims(int k) const;

 private:
  struct Consts {
    std::vector<float> w, b, alpha;  // widened weights, bias, PReLU alpha
    PackedWeights packed;            // the fast path's conv / FC weights
  };
  // Where a step's tensors live: the batch plan's arena, or one image's own arena (plan1_).
  struct Place {
    const GraphPlan* plan;
    float* arena;
    float* at(int tensor) const { return arena + plan->tensor(tensor).offset; }
  };
  void run_plain(const Step& s, const Consts& c, const Place& p);
  void run_fast(const Step& s, const Consts& c, const Place& p);
  Step for_images(const Step& s, int count) const;  // s with its batch extents for `count`
  float* buf(int tensor) { return arena_.data() + plan_.tensor(tensor).offset; }
  void run_per_image(const float* input, int images);

  CpuPath path_;
  GraphPlan plan_;
  std::vector<Consts> consts_;  // per step
  std::vector<float> arena_;
  // Whole images per thread need arenas of their own: the batch arena reuses a buffer once
  // its last step has run for all images, which images running side by side would break.
  GraphPlan plan1_;                        // the same steps for one image (Fast, batch > 1)
  std::vector<std::vector<float>> arenas1_;  // one per image, made on first use
  int images_ = 0;  // of the last run
};

}  // namespace haptic::detector
