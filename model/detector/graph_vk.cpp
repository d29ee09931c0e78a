#include "model/detector/graph_vk.h"

#include "model/io/array.h"

#include <map>
#include <stdexcept>
#include <string>

namespace haptic::detector {

using tflite::OpType;

namespace {

// A constant's values as fp16 halves: the file's own where it stores fp16 (all of the
// MediaPipe models' filters); float32 constants are rounded (hand-built test graphs).
std::vector<uint16_t> halves_of(const tflite::Tensor& t) {
  if (t.kind == tflite::Tensor::Kind::ConstF16) return t.f16;
  std::vector<float> v = t.values_f32();
  std::vector<uint16_t> h(v.size());
  for (size_t i = 0; i < v.size(); ++i) h[i] = float_to_half(v[i]);
  return h;
}

}  // namespace

GraphVk::GraphVk(const tflite::Model& m, ops::Device& dev, int batch, ops::ConvKernel kernel)
    : dev_(dev), kernel_(kernel), plan_(plan_graph(m, batch, PlanOptions{true})) {
  // Weights first, then the activations, all in one arena: one block where they fit.
  size_t weight_bytes = 0;
  for (const Step& s : plan_.steps) {
    for (int t : {s.weights, s.bias, s.prelu})
      if (t >= 0) weight_bytes += size_t(m.tensor(t).numel()) * 4 + 256;
  }
  arena_ = std::make_unique<hvk::Arena>(dev_.ctx(), weight_bytes + plan_.arena_floats * 4 + (1 << 20));
  std::map<int, hvk::Slice> f16_done, f32_done;  // a constant shared by steps goes up once
  auto upload = [&](const void* p, size_t bytes) {
    hvk::Slice s = arena_->alloc(bytes);
    dev_.xfer().upload(s, p, bytes);
    return s;
  };
  auto f16 = [&](int t) {
    auto it = f16_done.find(t);
    if (it != f16_done.end()) return it->second;
    std::vector<uint16_t> h = halves_of(m.tensor(t));
    h.resize((h.size() + 1) / 2 * 2, 0);  // whole uints
    return f16_done[t] = upload(h.data(), h.size() * 2);
  };
  auto f32 = [&](int t) {
    auto it = f32_done.find(t);
    if (it != f32_done.end()) return it->second;
    std::vector<float> v = m.tensor(t).values_f32();
    return f32_done[t] = upload(v.data(), v.size() * 4);
  };
  consts_.resize(plan_.steps.size());
  for (size_t k = 0; k < plan_.steps.size(); ++k) {
    const Step& s = plan_.steps[k];
    Consts& c = consts_[k];
    if (s.type == OpType::PRelu) c.alpha = f32(s.weights);
    else if (s.weights >= 0) c.w = f16(s.weights);
    if (s.bias >= 0) c.b = f32(s.bias);
    if (s.prelu >= 0) c.alpha = f32(s.prelu);
  }
  activations_ = arena_->alloc(std::max<size_t>(plan_.arena_floats, 1) * 4);
  outputs_.resize(plan_.outputs.size());
}

size_t GraphVk::input_size() const { return plan_.tensor(plan_.input).count; }

hvk::Slice GraphVk::tensor_slice(int tensor) const {
  const TensorPlan& t = plan_.tensor(tensor);
  if (!t.activation || t.storage < 0)
    throw std::logic_error(plan_.where + ": tensor " + std::to_string(tensor) + " has no buffer");
  return activations_.sub(t.offset * 4, std::max<size_t>(t.count, 1) * 4);
}

void GraphVk::set_input(const float* input) {
  dev_.xfer().upload(tensor_slice(plan_.input), input, input_size() * 4);
}

void GraphVk::record() {
  for (size_t k = 0; k < plan_.steps.size(); ++k) record_step(plan_.steps[k], consts_[k]);
}

void GraphVk::fetch_outputs() {
  for (size_t k = 0; k < plan_.outputs.size(); ++k) {
    const int o = plan_.outputs[k];
    outputs_[k].resize(plan_.tensor(o).count);
    dev_.xfer().download(tensor_slice(o), outputs_[k].data(), outputs_[k].size() * 4);
  }
}

void GraphVk::run(const float* input) {
  set_input(input);
  dev_.rec().begin();
  record();
  dev_.rec().submit();
  fetch_outputs();
}

std::span<const float> GraphVk::output(int k) const { return outputs_.at(size_t(k)); }
const std::vector<int>& GraphVk::output_dims(int k) const {
  return plan_.tensor(plan_.outputs.at(size_t(k))).dims;
}

void GraphVk::record_step(const Step& s, const Consts& c) {
  ops::Gpu& g = dev_.gpu();
  auto in = [&](size_t i) { return tensor_slice(s.inputs.at(i)); };
  const hvk::Slice y = tensor_slice(s.output);
  // The recorder's label (copied when profiling): the op, and the window of a convolution.
  std::string label = tflite::op_name(s.type);
  if (s.type == OpType::Conv2D || s.type == OpType::DepthwiseConv2D)
    label += " " + std::to_string(s.win.kh) + "x" + std::to_string(s.win.kw);
  const char* name = label.c_str();
  switch (s.type) {
    case OpType::Conv2D:
    case OpType::DepthwiseConv2D: {
      ops::Epilogue ep;
      ep.bias = c.b;
      ep.act = s.win.act;
      if (s.residual >= 0) ep.res = tensor_slice(s.residual), ep.res_act = s.post_act;
      ep.alpha = c.alpha;
      if (s.type == OpType::Conv2D)
        ops::conv2d(g, {in(0), s.in, c.w, y, s.out, s.win, ep, kernel_}, name);
      else
        ops::depthwise_conv2d(g, {in(0), s.in, c.w, y, s.out, s.win, ep, kernel_}, name);
      break;
    }
    case OpType::FullyConnected: {
      // ops::linear's own epilogue is bias (+ GELU); a fused activation, residual or PReLU (none
      // in the models' FCs, but the plan may fold them) follow as elementwise passes in place.
      ops::Linear l;
      l.x = in(0);
      l.w = c.w;
      l.w_f16 = true;
      l.b = c.b;
      l.y = y;
      l.M = s.fc_rows;
      l.N = s.fc_out;
      l.K = s.fc_in;
      ops::linear(g, l, name);
      const size_t n = size_t(s.fc_rows) * s.fc_out;
      if (s.act != tflite::Activation::None) ops::activation(g, y, y, n, s.act, name);
      if (s.residual >= 0) ops::add_act(g, y, tensor_slice(s.residual), y, n, s.post_act, name);
      if (s.prelu >= 0) ops::prelu(g, y, c.alpha, y, size_t(s.fc_rows), s.fc_out, name);
      break;
    }
    case OpType::Add:
      ops::add_act(g, in(0), in(1), y, s.in.size(), s.act, name);
      break;
    case OpType::PRelu:
      ops::prelu(g, in(0), c.alpha, y, size_t(s.in.n) * s.in.h * s.in.w, s.in.c, name);
      break;
    case OpType::Logistic:
      ops::logistic(g, in(0), y, s.in.size(), name);
      break;
    case OpType::MaxPool2D:
      ops::max_pool2d(g, in(0), s.in, y, s.out, s.win, name);
      break;
    case OpType::Pad:
      ops::pad(g, in(0), s.in, y, s.out, s.pads, name);
      break;
    case OpType::ResizeBilinear:
      ops::resize_bilinear(g, in(0), s.in, y, s.out, s.align_corners, s.half_pixel_centers, name);
      break;
    case OpType::Mean:
      ops::mean_hw(g, in(0), s.in, y, name);
      break;
    case OpType::Reshape:
      break;  // a view: the output shares the input's buffer
    case OpType::Concatenation: {
      size_t total = 0, off = 0;
      for (size_t inner : s.concat_inner) total += inner;
      for (size_t i = 0; i < s.inputs.size(); ++i) {
        ops::concat_part(g, in(i), s.concat_outer, s.concat_inner[i], y, total, off, name);
        off += s.concat_inner[i];
      }
      break;
    }
  }
}

}  // namespace haptic::detector
