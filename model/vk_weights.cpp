#include "model/vk_weights.h"

#include <cstring>

namespace haptic {

VkWeightLoader::VkWeightLoader(const Weights& w, ops::Device& dev, hvk::Arena& arena, bool force_f16)
    : w_(w), dev_(dev), arena_(arena), force_f16_(force_f16) {}

std::vector<float> VkWeightLoader::host(const std::string& key, const std::vector<int64_t>& shape) const {
  const Array& a = w_.get(key);
  if (a.shape != shape) {
    Array want;
    want.shape = shape;
    throw InputError(w_.source + ": tensor '" + key + "' has shape " + a.shape_str() +
                     ", the configuration expects " + want.shape_str());
  }
  return a.to_f32();
}

hvk::Slice VkWeightLoader::floats(const std::vector<float>& v) {
  hvk::Slice s = arena_.alloc(v.size() * sizeof(float));
  dev_.xfer().upload(s, v.data(), v.size() * sizeof(float));
  return s;
}

hvk::Slice VkWeightLoader::matrix(const std::vector<float>& w, const Array* half_source,
                                  int64_t first, int64_t count) {
  if (!force_f16_ && !half_source) {
    std::vector<float> part(w.begin() + first, w.begin() + first + count);
    return floats(part);
  }
  // Packed halves, two per 32-bit word; an odd count gets a zero pad.
  std::vector<uint16_t> h(static_cast<size_t>(count + (count & 1)), 0);
  if (half_source)
    std::memcpy(h.data(), half_source->data<uint16_t>() + first, count * sizeof(uint16_t));
  else
    for (int64_t i = 0; i < count; ++i) h[i] = float_to_half(w[first + i]);
  hvk::Slice s = arena_.alloc(h.size() * sizeof(uint16_t));
  dev_.xfer().upload(s, h.data(), h.size() * sizeof(uint16_t));
  return s;
}

VkLinear VkWeightLoader::linear(const std::string& prefix, int out, int in, bool bias, int row0,
                                int rows, const std::vector<int64_t>& wshape) {
  const std::string wk = prefix + ".weight";
  std::vector<float> w = host(wk, wshape.empty() ? std::vector<int64_t>{out, in} : wshape);
  const Array& a = w_.get(wk);
  VkLinear l;
  l.out = rows < 0 ? out : rows;
  l.in = in;
  l.f16 = force_f16_ || a.dtype == DType::F16;
  l.w = matrix(w, a.dtype == DType::F16 ? &a : nullptr, int64_t(row0) * in, int64_t(l.out) * in);
  if (bias) {
    auto b = host(prefix + ".bias", {out});
    l.b = floats(std::vector<float>(b.begin() + row0, b.begin() + row0 + l.out));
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
