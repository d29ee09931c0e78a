#include "model/detector/graph_cpu.h"

#include "model/io/array.h"
#include "model/ref/conv_ref.h"
#include "model/ref/gemm.h"

#include <algorithm>
#include <cstring>

namespace haptic::detector {

namespace {

using tflite::Activation;
using tflite::OpType;

inline float activate(float v, Activation a) {
  // Branch-free, so the epilogue loops vectorise.
  if (a == Activation::Relu) return std::max(v, 0.f);
  if (a == Activation::Relu6) return std::min(std::max(v, 0.f), 6.f);
  return v;
}

// Threads only where the work outweighs waking them (a few µs).
inline bool worth_threads(size_t elems) { return elems > 32768; }

// What a fused step does after its sum: y = prelu(post(act(y + bias) + residual)).
struct Epilogue {
  const float* bias = nullptr;
  Activation act = Activation::None;
  const float* residual = nullptr;  // same layout as y
  Activation post = Activation::None;
  const float* alpha = nullptr;     // per channel
};

// One row of C channels; the branches on the options are hoisted out of the channel loop.
inline void epilogue_row(float* y, int C, const Epilogue& e, const float* res) {
  if (e.bias)
    for (int c = 0; c < C; ++c) y[c] += e.bias[c];
  if (e.act != Activation::None)
    for (int c = 0; c < C; ++c) y[c] = activate(y[c], e.act);
  if (res)
    for (int c = 0; c < C; ++c) y[c] += res[c];
  if (e.post != Activation::None)
    for (int c = 0; c < C; ++c) y[c] = activate(y[c], e.post);
  if (e.alpha)
    for (int c = 0; c < C; ++c) y[c] = y[c] >= 0.f ? y[c] : e.alpha[c] * y[c];
}

void epilogue_rows(float* y, size_t rows, int C, const Epilogue& e) {
  if (!e.bias && e.act == Activation::None && !e.residual && e.post == Activation::None && !e.alpha)
    return;
#pragma omp parallel for schedule(static) if (worth_threads(rows * size_t(C)))
  for (long r = 0; r < long(rows); ++r)
    epilogue_row(y + size_t(r) * C, C, e, e.residual ? e.residual + size_t(r) * C : nullptr);
}

// Patches of a KH×KW window for every output pixel, (ky, kx, i) fastest-last as the filter
// (O, KH, KW, I) stores them; padded taps are zeros.
void im2col(const float* x, ref::Nhwc xs, ref::Nhwc ys, const ref::Window& win, float* col) {
  const auto ay = ref::tflite_axis(xs.h, win.kh, win.stride_h, win.padding);
  const auto ax = ref::tflite_axis(xs.w, win.kw, win.stride_w, win.padding);
  const size_t K = size_t(win.kh) * win.kw * xs.c;
  const long rows = long(ys.n) * ys.h;
#pragma omp parallel for schedule(static) if (worth_threads(size_t(rows) * ys.w * K))
  for (long r = 0; r < rows; ++r) {
    const int n = int(r / ys.h), oy = int(r % ys.h);
    for (int ox = 0; ox < ys.w; ++ox) {
      float* dst = col + (size_t(r) * ys.w + ox) * K;
      for (int ky = 0; ky < win.kh; ++ky) {
        const int iy = oy * win.stride_h - ay.before + ky;
        for (int kx = 0; kx < win.kw; ++kx, dst += xs.c) {
          const int ix = ox * win.stride_w - ax.before + kx;
          if (iy < 0 || iy >= xs.h || ix < 0 || ix >= xs.w) {
            std::fill(dst, dst + xs.c, 0.f);
            continue;
          }
          const float* src = x + ((size_t(n) * xs.h + iy) * xs.w + ix) * xs.c;
          std::copy(src, src + xs.c, dst);
        }
      }
    }
  }
}

// Depthwise convolution, one output row at a time: each tap adds x·w along the contiguous
// channels (the loop the compiler vectorises), then the epilogue runs on the row while it is
// in L1.
void depthwise_fast(const float* x, ref::Nhwc xs, const float* w, ref::Nhwc ys,
                    const ref::Window& win, float* y, const Epilogue& e) {
  const auto ay = ref::tflite_axis(xs.h, win.kh, win.stride_h, win.padding);
  const auto ax = ref::tflite_axis(xs.w, win.kw, win.stride_w, win.padding);
  const int C = xs.c;
  const long rows = long(ys.n) * ys.h;
  Epilogue rest = e;
  rest.bias = nullptr;  // the bias seeds the sums
#pragma omp parallel for schedule(static) if (worth_threads(ys.size() * win.kh * win.kw))
  for (long r = 0; r < rows; ++r) {
    const int n = int(r / ys.h), oy = int(r % ys.h);
    float* yrow = y + size_t(r) * ys.w * C;
    for (int ox = 0; ox < ys.w; ++ox) {
      float* acc = yrow + size_t(ox) * C;
      if (e.bias) std::copy(e.bias, e.bias + C, acc);
      else std::fill(acc, acc + C, 0.f);
      const int ix0 = ox * win.stride_w - ax.before;
      const int kx_lo = std::max(0, -ix0), kx_hi = std::min(win.kw, xs.w - ix0);
      for (int ky = 0; ky < win.kh; ++ky) {
        const int iy = oy * win.stride_h - ay.before + ky;
        if (iy < 0 || iy >= xs.h) continue;
        const float* xr = x + ((size_t(n) * xs.h + iy) * xs.w + ix0) * C;
        const float* wr = w + size_t(ky) * win.kw * C;
        for (int kx = kx_lo; kx < kx_hi; ++kx) {
          const float* __restrict xp = xr + size_t(kx) * C;
          const float* __restrict wp = wr + size_t(kx) * C;
          float* __restrict ap = acc;
          for (int c = 0; c < C; ++c) ap[c] += xp[c] * wp[c];
        }
      }
    }
    for (int ox = 0; ox < ys.w; ++ox) {
      const size_t off = size_t(r) * ys.w * C + size_t(ox) * C;
      epilogue_row(yrow + size_t(ox) * C, C, rest, e.residual ? e.residual + off : nullptr);
    }
  }
}

}  // namespace

GraphCpu::GraphCpu(const tflite::Model& m, int batch, CpuPath path)
    : path_(path), plan_(plan_graph(m, batch, {.fuse = path == CpuPath::Fast})) {
  consts_.resize(plan_.steps.size());
  size_t scratch = 0;
  for (size_t k = 0; k < plan_.steps.size(); ++k) {
    const Step& s = plan_.steps[k];
    Consts& c = consts_[k];
    if (s.type == OpType::PRelu) c.alpha = m.tensor(s.weights).values_f32();
    else if (s.weights >= 0) c.w = m.tensor(s.weights).values_f32();
    if (s.bias >= 0) c.b = m.tensor(s.bias).values_f32();
    if (s.prelu >= 0) c.alpha = m.tensor(s.prelu).values_f32();
    const bool pointwise = s.win.kh == 1 && s.win.kw == 1 && s.win.stride_h == 1 && s.win.stride_w == 1;
    if (s.type == OpType::Conv2D && !pointwise)
      scratch = std::max(scratch, size_t(s.out.n) * s.out.h * s.out.w * s.win.kh * s.win.kw * s.in.c);
  }
  arena_.assign(plan_.arena_floats, 0.f);
  scratch_.assign(scratch, 0.f);
}

size_t GraphCpu::input_size() const { return plan_.tensor(plan_.input).count; }

std::span<const float> GraphCpu::output(int k) const {
  const TensorPlan& t = plan_.tensor(plan_.outputs.at(size_t(k)));
  return {arena_.data() + t.offset, t.count};
}

const std::vector<int>& GraphCpu::output_dims(int k) const {
  return plan_.tensor(plan_.outputs.at(size_t(k))).dims;
}

void GraphCpu::run(const float* input) {
  std::memcpy(buf(plan_.input), input, input_size() * sizeof(float));
  for (size_t k = 0; k < plan_.steps.size(); ++k) {
    if (path_ == CpuPath::Plain) run_plain(plan_.steps[k], consts_[k]);
    else run_fast(plan_.steps[k], consts_[k]);
  }
}

void GraphCpu::run_plain(const Step& s, const Consts& c) {
  const float* x = s.inputs.empty() ? nullptr : buf(s.inputs[0]);
  float* y = buf(s.output);
  const float* b = c.b.empty() ? nullptr : c.b.data();
  switch (s.type) {
    case OpType::Conv2D: ref::conv2d(x, s.in, c.w.data(), b, y, s.out, s.win); break;
    case OpType::DepthwiseConv2D: ref::depthwise_conv2d(x, s.in, c.w.data(), b, y, s.out, s.win); break;
    case OpType::MaxPool2D: ref::max_pool2d(x, s.in, y, s.out, s.win); break;
    case OpType::Add: ref::add(x, buf(s.inputs[1]), y, s.in.size(), s.act); break;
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
      for (int i : s.inputs) parts.push_back(buf(i));
      ref::concat(parts.data(), s.concat_inner.data(), int(parts.size()), s.concat_outer, y);
      break;
    }
  }
}

void GraphCpu::run_fast(const Step& s, const Consts& c) {
  Epilogue e;
  e.bias = c.b.empty() ? nullptr : c.b.data();
  e.residual = s.residual >= 0 ? buf(s.residual) : nullptr;
  e.post = s.post_act;
  e.alpha = s.prelu >= 0 ? c.alpha.data() : nullptr;
  const float* x = s.inputs.empty() ? nullptr : buf(s.inputs[0]);
  float* y = buf(s.output);
  switch (s.type) {
    case OpType::Conv2D: {
      e.act = s.win.act;
      const size_t M = size_t(s.out.n) * s.out.h * s.out.w;
      const int K = s.win.kh * s.win.kw * s.in.c, O = s.out.c;
      const bool pointwise = s.win.kh == 1 && s.win.kw == 1 && s.win.stride_h == 1 && s.win.stride_w == 1;
      const float* X = x;
      if (!pointwise) {
        im2col(x, s.in, s.out, s.win, scratch_.data());
        X = scratch_.data();
      }
      ref::gemm_nt(X, K, c.w.data(), K, y, O, int(M), O, K, 0.f);
      epilogue_rows(y, M, O, e);
      break;
    }
    case OpType::DepthwiseConv2D:
      e.act = s.win.act;
      depthwise_fast(x, s.in, c.w.data(), s.out, s.win, y, e);
      break;
    case OpType::FullyConnected:
      e.act = s.act;
      ref::gemm_nt(x, s.fc_in, c.w.data(), s.fc_in, y, s.fc_out, s.fc_rows, s.fc_out, s.fc_in, 0.f);
      epilogue_rows(y, size_t(s.fc_rows), s.fc_out, e);
      break;
    default: run_plain(s, c); break;  // the cheap ops (a few % of the time)
  }
}

}  // namespace haptic::detector
