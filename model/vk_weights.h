#pragma once
// Weights on the device, uploaded once. Matmul weights keep the file's precision (F16 stays
// packed halves, F32 stays float, or F32 is rounded to F16 when asked); biases, norms and
// tables are float32.
#include "model/io/weights.h"
#include "model/ops/device.h"

#include <string>
#include <vector>

namespace haptic {

struct VkLinear {
  hvk::Slice w, b;  // b empty when the layer has none
  bool f16 = false;
  int out = 0, in = 0;
};

struct VkNorm {
  hvk::Slice g, b;
};

class VkWeightLoader {
 public:
  VkWeightLoader(const Weights& w, ops::Device& dev, hvk::Arena& arena, bool force_f16);
  // `<prefix>.weight` (out, in) [+ `<prefix>.bias`], shapes checked. `rows` takes a band of
  // output rows (e.g. the v third of a fused qkv) when given.
  // `wshape` replaces the (out, in) shape check where the tensor is stored with more axes (the
  // patch convolution's (C, 3, p, p) is the (C, 3·p·p) matrix).
  VkLinear linear(const std::string& prefix, int out, int in, bool bias, int row0 = 0, int rows = -1,
                  const std::vector<int64_t>& wshape = {});
  // Several layers' rows stacked into one (the four readout layers become one matmul), with
  // `extra_bias` (same length as the stacked outputs) added to the bias.
  VkLinear stacked(const std::vector<std::string>& prefixes, const std::vector<int>& outs, int in,
                   const std::vector<float>& extra_bias);
  VkNorm norm(const std::string& prefix, int dim);
  hvk::Slice floats(const std::vector<float>& v);
  // The tensor as float32 after a shape check (InputError naming file, key and both shapes).
  std::vector<float> host(const std::string& key, const std::vector<int64_t>& shape) const;

 private:
  // Elements [first, first + count) of a weight, in the precision VkLinear::f16 says.
  hvk::Slice matrix(const Array& a, int64_t first, int64_t count);
  hvk::Slice upload(const void* data, size_t bytes);
  const Weights& w_;
  ops::Device& dev_;
  hvk::Arena& arena_;
  bool force_f16_;
};

}  // namespace haptic
