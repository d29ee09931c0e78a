#include "model/detector/graph_cpu.h"

#include "model/detector/cpu_pool.h"
#include "model/detector/depthwise_cpu.h"
#include "model/detector/gemm_epilogue.h"

#include "model/io/array.h"
#include "model/ref/conv_ref.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <stdexcept>
#include <string>

namespace haptic::detector {

using tflite::OpType;

namespace {

// Max-pool along contiguous channels, the valid taps of each window found once per pixel.
void max_pool_fast(const float* x, ref::Nhwc xs, float* y, ref::Nhwc ys, const ref::Window& win) {
  const int py = ref::tflite_axis(xs.h, win.kh, win.stride_h, win.padding).before;
  const int px = ref::tflite_axis(xs.w, win.kw, win.stride_w, win.padding).before;
  const int C = xs.c;
  const long rows = long(ys.n) * ys.h;
  const float six = 6.f;
  parallel_for(rows, [&](long r) {
    const int n = int(r / ys.h), oy = int(r % ys.h);
    const int iy0 = oy * win.stride_h - py;
    const int ky0 = std::max(0, -iy0), ky1 = std::min(win.kh, xs.h - iy0);
    for (int ox = 0; ox < ys.w; ++ox) {
      const int ix0 = ox * win.stride_w - px;
      const int kx0 = std::max(0, -ix0), kx1 = std::min(win.kw, xs.w - ix0);
      float* out = y + (size_t(r) * ys.w + ox) * C;
      bool first = true;
      for (int ky = ky0; ky < ky1; ++ky)
        for (int kx = kx0; kx < kx1; ++kx) {
          const float* in = x + ((size_t(n) * xs.h + iy0 + ky) * xs.w + ix0 + kx) * C;
          if (first) std::copy(in, in + C, out);
          else
            for (int c = 0; c < C; ++c) out[c] = std::max(out[c], in[c]);
          first = false;
        }
      if (win.act == tflite::Activation::Relu || win.act == tflite::Activation::Relu6)
        for (int c = 0; c < C; ++c) out[c] = std::max(out[c], 0.f);
      if (win.act == tflite::Activation::Relu6)
        for (int c = 0; c < C; ++c) out[c] = std::min(out[c], six);
    }
  }, ys.size() * win.kh * win.kw > 100000);
}

}  // namespace

GraphCpu::GraphCpu(const tflite::Model& m, int batch, CpuPath path)
    : path_(path), plan_(plan_graph(m, batch, {.fuse = path == CpuPath::Fast})) {
  consts_.resize(plan_.steps.size());
  for (size_t k = 0; k < plan_.steps.size(); ++k) {
    const Step& s = plan_.steps[k];
    Consts& c = consts_[k];
    if (s.type == OpType::PRelu) c.alpha = m.tensor(s.weights).values_f32();
    else if (s.weights >= 0) c.w = m.tensor(s.weights).values_f32();
    if (s.bias >= 0) c.b = m.tensor(s.bias).values_f32();
    if (s.prelu >= 0) c.alpha = m.tensor(s.prelu).values_f32();
    if (path_ == CpuPath::Fast && s.type == OpType::Conv2D)
      c.packed = pack_weights(c.w.data(), s.out.c, s.win.kh * s.win.kw * s.in.c);
    if (path_ == CpuPath::Fast && s.type == OpType::FullyConnected)
      c.packed = pack_weights(c.w.data(), s.fc_out, s.fc_in);
  }
  arena_.assign(plan_.arena_floats, 0.f);
  if (path_ == CpuPath::Fast && batch > 1) {
    plan1_ = plan_graph(m, 1, {.fuse = true});
    if (plan1_.steps.size() != plan_.steps.size())
      throw std::logic_error(m.where + ": the one-image plan has other steps than the batch plan");
  }
}

size_t GraphCpu::input_size() const { return plan_.tensor(plan_.input).count; }

std::span<const float> GraphCpu::output(int k) const {
  const TensorPlan& t = plan_.tensor(plan_.outputs.at(size_t(k)));
  return {arena_.data() + t.offset, t.count / size_t(plan_.batch) * size_t(images_)};
}

std::vector<int> GraphCpu::output_dims(int k) const {
  std::vector<int> d = plan_.tensor(plan_.outputs.at(size_t(k))).dims;
  d[0] = images_;
  return d;
}

Step GraphCpu::for_images(const Step& s, int count) const {
  if (count == plan_.batch) return s;
  // Every batch extent of a step is (per image) · batch.
  auto scale = [&](auto v) { return v / decltype(v)(plan_.batch) * decltype(v)(count); };
  Step t = s;
  t.in.n = scale(s.in.n);
  t.out.n = scale(s.out.n);
  t.fc_rows = scale(s.fc_rows);
  t.concat_outer = scale(s.concat_outer);
  return t;
}

void GraphCpu::run_per_image(const float* input, int images) {
  if (arenas1_.size() < size_t(images)) arenas1_.resize(size_t(images));
  for (int i = 0; i < images; ++i)
    if (arenas1_[size_t(i)].size() < plan1_.arena_floats) arenas1_[size_t(i)].assign(plan1_.arena_floats, 0.f);
  parallel_for(images, [&](long i) {
    const Place own{&plan1_, arenas1_[size_t(i)].data()};
    const size_t in = plan1_.tensor(plan1_.input).count;
    // From the caller's images: the batch arena's input buffer may be reused by the outputs
    // other images are writing.
    std::memcpy(own.at(plan1_.input), input + size_t(i) * in, in * sizeof(float));
    for (size_t k = 0; k < plan1_.steps.size(); ++k) run_fast(plan1_.steps[k], consts_[k], own);
    for (int o : plan_.outputs) {
      const size_t n = plan1_.tensor(o).count;
      std::memcpy(buf(o) + size_t(i) * n, own.at(o), n * sizeof(float));
    }
  });
}

void GraphCpu::run(const float* input, int images, std::vector<double>* step_ms) {
  if (images < 0) images = plan_.batch;
  if (images < 1 || images > plan_.batch)
    throw std::invalid_argument("GraphCpu::run: " + std::to_string(images) + " images, planned for 1.." +
                                std::to_string(plan_.batch));
  images_ = images;
  if (step_ms) step_ms->assign(plan_.steps.size(), 0.0);
  // With at least as many images as threads (a frame's hands), each thread runs whole images:
  // no synchronisation inside the graph at all. Otherwise (one palm image) the operators
  // split their rows.
  const bool per_image = path_ == CpuPath::Fast && !step_ms && pool_threads() > 1 &&
                         images >= pool_threads();
  if (per_image) {
    run_per_image(input, images);
    return;
  }
  std::memcpy(buf(plan_.input), input, input_size() / size_t(plan_.batch) * images * sizeof(float));
  const Place whole{&plan_, arena_.data()};
  for (size_t k = 0; k < plan_.steps.size(); ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    const Step s = for_images(plan_.steps[k], images);
    if (path_ == CpuPath::Plain) run_plain(s, consts_[k], whole);
    else run_fast(s, consts_[k], whole);
    if (step_ms)
      (*step_ms)[k] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
}

void GraphCpu::run_plain(const Step& s, const Consts& c, const Place& p) {
  const float* x = s.inputs.empty() ? nullptr : p.at(s.inputs[0]);
  float* y = p.at(s.output);
  const float* b = c.b.empty() ? nullptr : c.b.data();
  switch (s.type) {
    case OpType::Conv2D: ref::conv2d(x, s.in, c.w.data(), b, y, s.out, s.win); break;
    case OpType::DepthwiseConv2D: ref::depthwise_conv2d(x, s.in, c.w.data(), b, y, s.out, s.win); break;
    case OpType::MaxPool2D: ref::max_pool2d(x, s.in, y, s.out, s.win); break;
    case OpType::Add: ref::add(x, p.at(s.inputs[1]), y, s.in.size(), s.act); break;
    case OpType::PRelu: ref::prelu(x, c.alpha.data(), y, size_t(s.in.n), s.in.c); break;
    case OpType::Logistic: ref::logistic(x, y, s.in.size()); break;
    case OpType::Pad: ref::pad(x, s.in, y, s.out, s.pads); break;
    case OpType::ResizeBilinear:
      ref::resize_bilinear(x, s.in, y, s.out, s.align_corners, s.half_pixel_centers);
      break;
    case OpType::Mean: ref::mean_hw(x, s.in, y); break;
    case OpType::FullyConnected:
      ref::fully_connected(x, s.fc_rows, s.fc_in, c.w.data(), b, y, s.fc_out, s.act);
      break;
    case OpType::Reshape: break;  // a view: the output is the input's buffer
    case OpType::Concatenation: {
      std::vector<const float*> parts;
      for (int i : s.inputs) parts.push_back(p.at(i));
      ref::concat(parts.data(), s.concat_inner.data(), int(parts.size()), s.concat_outer, y);
      break;
    }
  }
}

void GraphCpu::run_fast(const Step& s, const Consts& c, const Place& p) {
  Epilogue e;
  e.bias = c.b.empty() ? nullptr : c.b.data();
  e.residual = s.residual >= 0 ? p.at(s.residual) : nullptr;
  e.post = s.post_act;
  e.alpha = s.prelu >= 0 ? c.alpha.data() : nullptr;
  const float* x = s.inputs.empty() ? nullptr : p.at(s.inputs[0]);
  float* y = p.at(s.output);
  switch (s.type) {
    case OpType::Conv2D: {
      e.act = s.win.act;
      const bool pointwise = s.win.kh == 1 && s.win.kw == 1 && s.win.stride_h == 1 && s.win.stride_w == 1;
      if (pointwise) gemm_epilogue(x, size_t(s.in.c), size_t(s.out.n) * s.out.h * s.out.w, c.packed, y, e);
      else conv_epilogue(x, s.in, s.out, s.win, c.packed, y, e);
      break;
    }
    case OpType::DepthwiseConv2D:
      e.act = s.win.act;
      depthwise_conv(x, s.in, c.w.data(), s.out, s.win, y, e);
      break;
    case OpType::FullyConnected:
      e.act = s.act;
      gemm_epilogue(x, size_t(s.fc_in), size_t(s.fc_rows), c.packed, y, e);
      break;
    case OpType::MaxPool2D: max_pool_fast(x, s.in, y, s.out, s.win); break;
    default: run_plain(s, c, p); break;  // the cheap ops (a few % of the time)
  }
}

}  // namespace haptic::detector
