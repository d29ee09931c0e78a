#include "host/track_boxes.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

// The smoothing below reproduces PyTorch's rounding operation by operation: products and sums
// that PyTorch rounds separately must not be fused into one FMA by the compiler (GCC fuses by
// default in C++, even in ISO mode, once -march allows FMA). Fused steps are written std::fma.
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif

namespace haptic {

std::optional<FilledTrack> fill_gaps(const std::vector<std::optional<Box>>& boxes, std::string* why,
                                     double min_fraction) {
  const size_t n = boxes.size();
  std::vector<size_t> have;
  for (size_t t = 0; t < n; ++t)
    if (boxes[t]) have.push_back(t);
  // At least one box whatever the fraction: the gaps are filled from the boxes there are.
  if (n == 0 || have.empty() || double(have.size()) < min_fraction * double(n)) {
    if (why) {
      char rule[96];
      if (min_fraction == kMinTrackFrames)
        std::snprintf(rule, sizeof rule, "fewer than half, --min-track-frames %g", min_fraction);
      else
        std::snprintf(rule, sizeof rule, "fewer than %g%%, --min-track-frames %g", 100 * min_fraction, min_fraction);
      *why = "boxes in " + std::to_string(have.size()) + " of " + std::to_string(n) + " frames (" + rule +
             "): track skipped";
    }
    return std::nullopt;
  }
  FilledTrack out;
  out.boxes.resize(n);
  out.valid.assign(n, false);
  for (size_t t : have) out.boxes[t] = *boxes[t], out.valid[t] = true;
  for (size_t t = 0; t < have.front(); ++t) out.boxes[t] = *boxes[have.front()];
  for (size_t t = have.back() + 1; t < n; ++t) out.boxes[t] = *boxes[have.back()];
  // Interior gaps: centre and size move linearly from the box before to the box after.
  for (size_t i = 0; i + 1 < have.size(); ++i) {
    size_t a = have[i], b = have[i + 1];
    if (b == a + 1) continue;
    const Box& A = *boxes[a];
    const Box& B = *boxes[b];
    double acx = 0.5 * (double(A.x1) + A.x2), acy = 0.5 * (double(A.y1) + A.y2);
    double bcx = 0.5 * (double(B.x1) + B.x2), bcy = 0.5 * (double(B.y1) + B.y2);
    double aw = double(A.x2) - A.x1, ah = double(A.y2) - A.y1;
    double bw = double(B.x2) - B.x1, bh = double(B.y2) - B.y1;
    for (size_t t = a + 1; t < b; ++t) {
      double u = double(t - a) / double(b - a);
      double cx = acx + u * (bcx - acx), cy = acy + u * (bcy - acy);
      double w = aw + u * (bw - aw), h = ah + u * (bh - ah);
      out.boxes[t] = Box{float(cx - 0.5 * w), float(cy - 0.5 * h), float(cx + 0.5 * w),
                         float(cy + 0.5 * h)};
    }
  }
  return out;
}

CentreScale centre_scale(const std::vector<Box>& boxes) {
  CentreScale cs;
  cs.centre.resize(boxes.size() * 2);
  cs.scale.resize(boxes.size() * 2);
  for (size_t t = 0; t < boxes.size(); ++t) {
    const Box& b = boxes[t];
    cs.centre[2 * t] = (b.x1 + b.x2) / 2.0f;
    cs.centre[2 * t + 1] = (b.y1 + b.y2) / 2.0f;
    float w = b.x2 - b.x1, h = b.y2 - b.y1;
    cs.scale[2 * t] = w * 1.5f / 100.0f;
    cs.scale[2 * t + 1] = h * 1.5f / 100.0f;
  }
  return cs;
}

namespace {

// torch.norm of a contiguous float32 CPU tensor as Debian's torch 1.13 (AVX2 build) computes
// it: eight lanes accumulated with FMA, the lanes folded left to right, then the remainder in
// groups of four with rounded squares and the last ones with FMA; measured bit for bit in
// tests/py/ref_pipeline.py.
float torch_norm(const float* x, size_t n) {
  float lane[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  size_t d = 0;
  for (; d + 8 <= n; d += 8)
    for (int j = 0; j < 8; ++j) lane[j] = std::fma(x[d + j], x[d + j], lane[j]);
  float acc = lane[0];
  for (int j = 1; j < 8; ++j) acc = acc + lane[j];
  size_t quads = (n - d) / 4 * 4;
  for (size_t k = d; k < d + quads; ++k) {
    float sq = x[k] * x[k];
    acc = acc + sq;
  }
  for (size_t k = d + quads; k < n; ++k) acc = std::fma(x[k], x[k], acc);
  return std::sqrt(acc);
}

// d(k * |a|)/da = k * (a / |a|), and 0 where |a| = 0 (PyTorch's masked norm backward).
void norm_grad(const std::vector<float>& a, float k, std::vector<float>& g) {
  float nrm = torch_norm(a.data(), a.size());
  g.resize(a.size());
  for (size_t i = 0; i < a.size(); ++i) {
    float q = nrm == 0.0f ? 0.0f : a[i] / nrm;
    g[i] = k * q;
  }
}

// Second differences a[t] = (x[t+2] - 2 x[t+1]) + x[t] of a (T, 2) array, as the slicing
// expression x[2:] - 2*x[1:-1] + x[:-2] rounds them.
void second_diff(const std::vector<float>& x, size_t T, std::vector<float>& a) {
  a.resize(T >= 2 ? (T - 2) * 2 : 0);
  for (size_t t = 0; t + 2 < T; ++t)
    for (int j = 0; j < 2; ++j) {
      float twice = 2.0f * x[2 * (t + 1) + j];
      float d = x[2 * (t + 2) + j] - twice;
      a[2 * t + j] = d + x[2 * t + j];
    }
}

// The adjoint of second_diff, summed in the order autograd accumulates the three slices.
void second_diff_adjoint(const std::vector<float>& g, size_t T, std::vector<float>& gx) {
  gx.assign(T * 2, 0.0f);
  for (size_t t = 0; t < T; ++t)
    for (int j = 0; j < 2; ++j) {
      float s = 0.0f;
      if (t + 2 < T) s = s + g[2 * t + j];
      if (t >= 1 && t + 1 < T) {
        float m2 = -2.0f * g[2 * (t - 1) + j];
        s = s + m2;
      }
      if (t >= 2) s = s + g[2 * (t - 2) + j];
      gx[2 * t + j] = s;
    }
}

struct AdamW {
  // torch.optim.AdamW's defaults as the official demo sets them.
  static constexpr double lr = 1e-3, beta1 = 0.9, beta2 = 0.999, eps = 1e-8, weight_decay = 0.01;
  std::vector<float> m, v;
  explicit AdamW(size_t n) : m(n, 0.0f), v(n, 0.0f) {}

  // One step of torch 1.13's _single_tensor_adamw: Python floats are doubles; each tensor
  // operation takes its scalar as float32 and rounds once (add with alpha and addcmul fuse,
  // as their AVX2 kernels do).
  void step(std::vector<float>& p, const std::vector<float>& g, int step) {
    const float decay = float(1.0 - lr * weight_decay);
    const float b1 = float(beta1), one_minus_b1 = float(1.0 - beta1);
    const float b2 = float(beta2), one_minus_b2 = float(1.0 - beta2);
    const double bc1 = 1.0 - std::pow(beta1, double(step));
    const double bc2 = 1.0 - std::pow(beta2, double(step));
    const float neg_step_size = float(-(lr / bc1));
    const float bc2_sqrt = float(std::sqrt(bc2));
    const float epsf = float(eps);
    for (size_t i = 0; i < p.size(); ++i) {
      p[i] = p[i] * decay;
      m[i] = m[i] * b1;
      m[i] = std::fma(g[i], one_minus_b1, m[i]);
      v[i] = v[i] * b2;
      float sg = one_minus_b2 * g[i];
      v[i] = std::fma(sg, g[i], v[i]);
      float root = std::sqrt(v[i]);
      float scaled = root / bc2_sqrt;
      float denom = scaled + epsf;
      float num = neg_step_size * m[i];
      float upd = num / denom;
      p[i] = p[i] + upd;
    }
  }
};

}  // namespace

CentreScale smooth_official(const CentreScale& in, int steps) {
  const size_t T = in.frames();
  const size_t n = T * 2;
  // The weights of the objective, rounded as autograd's products of float32 scalars are.
  const float k_acc_c = 0.02f, k_acc_s = 10.0f;
  const float k_reg_c = 0.05f * 0.02f, k_reg_s = 0.05f * 10.0f;

  std::vector<float> dc(n, 0.0f), ds(n, 0.0f);
  AdamW opt_c(n), opt_s(n);
  std::vector<float> x, a, g, gx, greg, grad(n);
  auto gradient = [&](const std::vector<float>& base, const std::vector<float>& delta, float k_acc,
                      float k_reg) {
    x.resize(n);
    for (size_t i = 0; i < n; ++i) x[i] = base[i] + delta[i];
    second_diff(x, T, a);
    norm_grad(a, k_acc, g);
    second_diff_adjoint(g, T, gx);
    norm_grad(delta, k_reg, greg);
    for (size_t i = 0; i < n; ++i) grad[i] = gx[i] + greg[i];
  };
  for (int s = 1; s <= steps; ++s) {
    // Both gradients come from the same forward pass, before either parameter moves.
    gradient(in.centre, dc, k_acc_c, k_reg_c);
    std::vector<float> grad_c = grad;
    gradient(in.scale, ds, k_acc_s, k_reg_s);
    opt_c.step(dc, grad_c, s);
    opt_s.step(ds, grad, s);
  }
  CentreScale out = in;
  for (size_t i = 0; i < n; ++i) {
    out.centre[i] = in.centre[i] + dc[i];
    out.scale[i] = in.scale[i] + ds[i];
  }
  return out;
}

CentreScale smooth(const CentreScale& in, BoxSmoothing mode) {
  return mode == BoxSmoothing::Official ? smooth_official(in) : in;
}

std::vector<float> crop_sides(const CentreScale& cs, float box_scale) {
  std::vector<float> side(cs.frames());
  for (size_t t = 0; t < side.size(); ++t) {
    float m = std::max(cs.scale[2 * t], cs.scale[2 * t + 1]);
    side[t] = 200.0f * m * box_scale;
  }
  return side;
}

float window_box_size(const std::vector<float>& sides, const std::vector<int64_t>& slot_frames) {
  if (slot_frames.empty()) throw std::invalid_argument("window_box_size: empty window");
  float sum = 0.0f;
  for (int64_t f : slot_frames) sum = sum + sides.at(static_cast<size_t>(f));
  return sum / float(slot_frames.size());
}

}  // namespace haptic
