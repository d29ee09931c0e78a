#include "model/vk_weights.h"

#include <cstring>
#include <stdexcept>

namespace haptic {

VkWeightLoader::VkWeightLoader(const Weights& w, ops::Device& dev, hvk::Arena& arena, bool force_f16)
    : w_(w), dev_(dev), arena_(arena), force_f16_(force_f16) {}

std::vector<float> VkWeightLoader::host(const std::string& key, const std::vector<int64_t>& shape) const {
  return w_.get(key, shape).to_f32();
}

hvk::Slice VkWeightLoader::upload(const void* data, size_t bytes) {
  hvk::Slice s = arena_.alloc(bytes);
  dev_.xfer().upload(s, data, bytes);
  return s;
}

hvk::Slice VkWeightLoader::floats(const std::vector<float>& v) {
  return upload(v.data(), v.size() * sizeof(float));
}

hvk::Slice VkWeightLoader::matrix(const Array& a, int64_t first, int64_t count) {
  // Weights hold F32 or F16 (load_weights refuses the rest). Both go up from the file's own
  // bytes, with no host copy of a 2.8 GB model, unless float32 is to be rounded.
  if (a.dtype != DType::F32 && a.dtype != DType::F16)
    throw std::invalid_argument(w_.source + ": a " + dtype_name(a.dtype) + " weight matrix");
  if (a.dtype == DType::F32 && !force_f16_) return upload(a.data<float>() + first, count * sizeof(float));
  // Packed halves, two per 32-bit word; an odd count gets a zero pad.
  std::vector<uint16_t> h(static_cast<size_t>(count + (count & 1)), 0);
  if (a.dtype == DType::F16) {
    std::memcpy(h.data(), a.data<uint16_t>() + first, count * sizeof(uint16_t));
  } else {
    const float* w = a.data<float>() + first;
    for (int64_t i = 0; i < count; ++i) h[i] = float_to_half(w[i]);
  }
  return upload(h.data(), h.size() * sizeof(uint16_t));
}

VkLinear VkWeightLoader::linear(const std::string& prefix, int out, int in, bool bias, int row0,
                                int rows, const std::vector<int64_t>& wshape) {
  const Array& a = w_.get(prefix + ".weight", wshape.empty() ? std::vector<int64_t>{out, in} : wshape);
  VkLinear l;
  l.out = rows < 0 ? out : rows;
  l.in = in;
  l.f16 = force_f16_ || a.dtype == DType::F16;
  l.w = matrix(a, int64_t(row0) * in, int64_t(l.out) * in);
  if (bias) {
    const std::vector<float> b = host(prefix + ".bias", {out});
    l.b = upload(b.data() + row0, size_t(l.out) * sizeof(float));
  }
  return l;
}

VkLinear VkWeightLoader::stacked(const std::vector<std::string>& prefixes, const std::vector<int>& outs,
                                 int in, const std::vector<float>& extra_bias) {
  std::vector<float> w, b;
  for (size_t i = 0; i < prefixes.size(); ++i) {
    auto wi = host(prefixes[i] + ".weight", {outs[i], in});
    auto bi = host(prefixes[i] + ".bias", {outs[i]});
    w.insert(w.end(), wi.begin(), wi.end());
    b.insert(b.end(), bi.begin(), bi.end());
  }
  for (size_t i = 0; i < b.size() && i < extra_bias.size(); ++i) b[i] += extra_bias[i];
  VkLinear l;
  l.out = static_cast<int>(b.size());
  l.in = in;
  // The readout is tiny and feeds every output: keep it float32.
  l.f16 = false;
  l.w = floats(w);
  l.b = floats(b);
  return l;
}

VkNorm VkWeightLoader::norm(const std::string& prefix, int dim) {
  return {floats(host(prefix + ".weight", {dim})), floats(host(prefix + ".bias", {dim}))};
}

}  // namespace haptic
