#include "model/detector/graph_plan.h"

#include "model/io/array.h"

#include <algorithm>
#include <map>
#include <numeric>

namespace haptic::detector {

namespace {

using tflite::OpType;
using tflite::Tensor;

std::string dims_str(const std::vector<int>& d) {
  std::string s = "[";
  for (size_t i = 0; i < d.size(); ++i) s += (i ? "," : "") + std::to_string(d[i]);
  return s + "]";
}

size_t count_of(const std::vector<int>& d) {
  size_t n = 1;
  for (int v : d) n *= size_t(std::max(v, 0));
  return n;
}

size_t round_up(size_t v, size_t a) { return (v + a - 1) / a * a; }

// Resolves one operator at a time; every refusal names the file, the operator and the
// expectation.
class Planner {
 public:
  Planner(const tflite::Model& m, int batch) : m_(m) {
    p_.where = m.where;
    p_.batch = batch;
    if (batch < 1) fail_file("batch " + std::to_string(batch) + ": expected at least 1 image");
    p_.tensors.resize(m.tensors.size());
    for (size_t i = 0; i < m.tensors.size(); ++i) {
      const Tensor& t = m.tensors[i];
      TensorPlan& tp = p_.tensors[i];
      tp.activation = !t.is_const();
      tp.dims.assign(t.shape.begin(), t.shape.end());
      tp.storage = tp.activation ? int(i) : -1;
    }
  }

  GraphPlan run(const PlanOptions& opt) {
    if (m_.inputs.size() != 1)
      fail_file("expected 1 graph input, the file has " + std::to_string(m_.inputs.size()));
    p_.input = m_.inputs[0];
    resolve_batch(p_.input, "the graph input");
    defined_.assign(m_.tensors.size(), false);
    defined_[size_t(p_.input)] = true;
    for (size_t i = 0; i < m_.tensors.size(); ++i)
      if (m_.tensors[i].is_const()) defined_[i] = true;
    for (int o = 0; o < int(m_.ops.size()); ++o) plan_op(o);
    for (int o : m_.outputs) {
      if (!defined_.at(size_t(o)) || !p_.tensors[size_t(o)].activation)
        fail_file("graph output tensor " + std::to_string(o) + " ('" + m_.tensor(o).name +
                  "') is not computed by any operator");
      p_.tensors[size_t(o)].graph_output = true;
      p_.outputs.push_back(o);
    }
    if (opt.fuse) fuse();
    plan_arena();
    return std::move(p_);
  }

 private:
  const tflite::Model& m_;
  GraphPlan p_;
  std::vector<bool> defined_;
  int op_ = -1;

  [[noreturn]] void fail_file(const std::string& what) const {
    throw InputError(m_.where + ": " + what);
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(m_.where + ": " + op_label(m_, op_) + ": " + what);
  }

  const Tensor& t(int i) const { return m_.tensor(i); }
  std::string tname(int i) const {
    return "tensor " + std::to_string(i) + " ('" + t(i).name + "') " + dims_str(t(i).shape);
  }

  // The file's activations are for one image: dim 0 is the batch, 1 in the file, N planned.
  void resolve_batch(int i, const char* role) {
    TensorPlan& tp = p_.tensors[size_t(i)];
    if (tp.dims.empty() || tp.dims[0] != 1)
      throw InputError(m_.where + ": " + (op_ >= 0 ? op_label(m_, op_) + ": " : "") + role +
                       " " + tname(i) + ": expected a leading batch dimension of 1");
    tp.dims[0] = p_.batch;
    // Bounded so every extent and index of the kernels fits an int (and no file can make the
    // arena absurd): 2^30 floats (4 GiB) per activation for the whole batch.
    double n = 1;
    for (int v : tp.dims) n *= double(std::max(v, 0));
    if (n > double(1 << 30))
      throw InputError(m_.where + ": " + (op_ >= 0 ? op_label(m_, op_) + ": " : "") + role + " " +
                       tname(i) + ": " + std::to_string(p_.batch) +
                       " images of it exceed 2^30 elements");
    tp.count = count_of(tp.dims);
  }

  int activation_input(const tflite::Op& op, size_t k, const char* role) {
    if (k >= op.inputs.size() || op.inputs[k] < 0) fail(std::string("missing ") + role);
    const int i = op.inputs[k];
    if (t(i).is_const()) fail(std::string(role) + " " + tname(i) + " is a constant; expected an activation");
    if (!defined_[size_t(i)]) fail(std::string(role) + " " + tname(i) + " is read before it is computed");
    return i;
  }

  int const_input(const tflite::Op& op, size_t k, const char* role, bool optional = false) {
    if (k >= op.inputs.size() || op.inputs[k] < 0) {
      if (optional) return -1;
      fail(std::string("missing ") + role);
    }
    const int i = op.inputs[k];
    if (!t(i).is_const()) fail(std::string(role) + " " + tname(i) + " must be a constant");
    return i;
  }

  void expect_const_shape(int i, const std::vector<int>& want, const char* role) {
    if (std::vector<int>(t(i).shape.begin(), t(i).shape.end()) != want)
      fail(std::string(role) + " " + tname(i) + ": expected shape " + dims_str(want));
  }

  void expect_float_const(int i, const char* role) {
    if (t(i).kind != Tensor::Kind::ConstF16 && t(i).kind != Tensor::Kind::ConstF32)
      fail(std::string(role) + " " + tname(i) + ": expected float weights");
  }

  const std::vector<int32_t>& int_const(int i, const char* role) {
    if (t(i).kind != Tensor::Kind::ConstI32) fail(std::string(role) + " " + tname(i) + ": expected int32 values");
    return t(i).i32;
  }

  // The output's shape as the operator implies it (batch N), checked against the file's.
  void set_output(Step& s, const tflite::Op& op, std::vector<int> dims_one_image) {
    if (op.outputs.size() != 1 || op.outputs[0] < 0)
      fail("expected 1 output, has " + std::to_string(op.outputs.size()));
    const int o = op.outputs[0];
    if (t(o).is_const()) fail("output " + tname(o) + " is a constant");
    if (defined_[size_t(o)]) fail("output " + tname(o) + " is written twice");
    if (std::vector<int>(t(o).shape.begin(), t(o).shape.end()) != dims_one_image)
      fail("output " + tname(o) + ": the operator's inputs give " + dims_str(dims_one_image));
    resolve_batch(o, "output");
    defined_[size_t(o)] = true;
    s.output = o;
    p_.tensors[size_t(o)].producer = int(p_.steps.size());
  }

  // CONV_2D and DEPTHWISE_CONV_2D: the NHWC input, the float filter and the optional bias;
  // returns the filter's shape for the op's own checks.
  const std::vector<int32_t>& filtered_input(Step& s, const tflite::Op& op) {
    const int x = activation_input(op, 0, "input");
    s.weights = const_input(op, 1, "filter");
    s.bias = const_input(op, 2, "bias", true);
    s.inputs = {x};
    s.in = nhwc_of(x, "input");
    expect_float_const(s.weights, "filter");
    return t(s.weights).shape;
  }

  ref::Nhwc nhwc_of(int i, const char* role) {
    const auto& d = t(i).shape;
    if (d.size() != 4) fail(std::string(role) + " " + tname(i) + ": expected 4 dimensions (NHWC)");
    for (int v : d)
      if (v < 1) fail(std::string(role) + " " + tname(i) + ": expected positive dimensions");
    return {p_.batch, d[1], d[2], d[3]};
  }

  // Consumers are recorded after the step is complete (its index is then known).
  void push(Step s) {
    const int idx = int(p_.steps.size());
    for (int i : s.inputs) p_.tensors[size_t(i)].consumers.push_back(idx);
    p_.steps.push_back(std::move(s));
  }

  void plan_window(Step& s, const tflite::Op& op, int kh, int kw, int out_c) {
    if (op.stride_h < 1 || op.stride_w < 1) fail("expected positive strides");
    s.win = {kh, kw, op.stride_h, op.stride_w, op.padding, op.activation};
    const auto ay = ref::tflite_axis(s.in.h, kh, op.stride_h, op.padding);
    const auto ax = ref::tflite_axis(s.in.w, kw, op.stride_w, op.padding);
    if (ay.out < 1 || ax.out < 1)
      fail("a " + std::to_string(kh) + "x" + std::to_string(kw) + " VALID window does not fit the input");
    s.out = {p_.batch, ay.out, ax.out, out_c};
  }

  void plan_op(int o) {
    op_ = o;
    const tflite::Op& op = m_.ops[size_t(o)];
    Step s;
    s.op = o;
    s.type = op.type;
    switch (op.type) {
      case OpType::Conv2D: {
        const auto& f = filtered_input(s, op);
        if (f.size() != 4 || f[3] != s.in.c || f[0] < 1 || f[1] < 1 || f[2] < 1)
          fail("filter " + tname(s.weights) + ": expected (O, KH, KW, " + std::to_string(s.in.c) + ")");
        plan_window(s, op, f[1], f[2], f[0]);
        if (s.bias >= 0) expect_const_shape(s.bias, {f[0]}, "bias"), expect_float_const(s.bias, "bias");
        s.macs = (long long)s.out.size() * f[1] * f[2] * s.in.c;
        set_output(s, op, {1, s.out.h, s.out.w, s.out.c});
        break;
      }
      case OpType::DepthwiseConv2D: {
        const auto& f = filtered_input(s, op);
        // TFLite's kernel takes the multiplier from the shapes (filter channels / input
        // channels), not from the option (0 in some converters' files): only 1 is supported.
        if (f.size() != 4 || f[0] != 1 || f[3] != s.in.c || f[1] < 1 || f[2] < 1)
          fail("filter " + tname(s.weights) + ": expected (1, KH, KW, " + std::to_string(s.in.c) +
               ") (depth multiplier 1)");
        plan_window(s, op, f[1], f[2], s.in.c);
        if (s.bias >= 0) expect_const_shape(s.bias, {s.in.c}, "bias"), expect_float_const(s.bias, "bias");
        s.macs = (long long)s.out.size() * f[1] * f[2];
        set_output(s, op, {1, s.out.h, s.out.w, s.out.c});
        break;
      }
      case OpType::MaxPool2D: {
        const int x = activation_input(op, 0, "input");
        s.inputs = {x};
        s.in = nhwc_of(x, "input");
        if (op.filter_h < 1 || op.filter_w < 1) fail("expected a positive pool window");
        plan_window(s, op, op.filter_h, op.filter_w, s.in.c);
        set_output(s, op, {1, s.out.h, s.out.w, s.out.c});
        break;
      }
      case OpType::Add: {
        const int a = activation_input(op, 0, "first input");
        const int b = activation_input(op, 1, "second input");
        if (t(a).shape != t(b).shape)
          fail("inputs " + tname(a) + " and " + tname(b) + ": expected equal shapes (no broadcasting)");
        s.inputs = {a, b};
        s.act = op.activation;
        flat_shape(s, a);
        set_output(s, op, std::vector<int>(t(a).shape.begin(), t(a).shape.end()));
        break;
      }
      case OpType::PRelu: {
        const int x = activation_input(op, 0, "input");
        s.weights = const_input(op, 1, "alpha");
        expect_float_const(s.weights, "alpha");
        s.inputs = {x};
        flat_shape(s, x);
        // Alpha broadcast against the trailing dims: the models use one per channel (1,1,C).
        const auto& al = t(s.weights).shape;
        const bool per_channel = !al.empty() && al.back() == s.in.c &&
                                 std::all_of(al.begin(), al.end() - 1, [](int v) { return v == 1; });
        if (!per_channel)
          fail("alpha " + tname(s.weights) + ": expected one value per channel (1, 1, " +
               std::to_string(s.in.c) + ")");
        set_output(s, op, std::vector<int>(t(x).shape.begin(), t(x).shape.end()));
        break;
      }
      case OpType::Logistic: {
        const int x = activation_input(op, 0, "input");
        s.inputs = {x};
        flat_shape(s, x);
        set_output(s, op, std::vector<int>(t(x).shape.begin(), t(x).shape.end()));
        break;
      }
      case OpType::Pad: {
        const int x = activation_input(op, 0, "input");
        const int pc = const_input(op, 1, "paddings");
        s.inputs = {x};
        s.in = nhwc_of(x, "input");
        expect_const_shape(pc, {4, 2}, "paddings");
        const auto& pv = int_const(pc, "paddings");
        for (int d = 0; d < 4; ++d)
          for (int k = 0; k < 2; ++k) {
            s.pads[d][k] = pv[size_t(d) * 2 + k];
            if (s.pads[d][k] < 0 || s.pads[d][k] > 4096)
              fail("paddings " + tname(pc) + ": expected values in [0, 4096]");
          }
        if (s.pads[0][0] || s.pads[0][1]) fail("paddings " + tname(pc) + ": the batch dimension must not be padded");
        s.out = {p_.batch, s.in.h + s.pads[1][0] + s.pads[1][1], s.in.w + s.pads[2][0] + s.pads[2][1],
                 s.in.c + s.pads[3][0] + s.pads[3][1]};
        set_output(s, op, {1, s.out.h, s.out.w, s.out.c});
        break;
      }
      case OpType::ResizeBilinear: {
        const int x = activation_input(op, 0, "input");
        const int sz = const_input(op, 1, "size");
        s.inputs = {x};
        s.in = nhwc_of(x, "input");
        expect_const_shape(sz, {2}, "size");
        const auto& v = int_const(sz, "size");
        if (v[0] < 1 || v[1] < 1 || v[0] > 16384 || v[1] > 16384)
          fail("size " + tname(sz) + ": expected positive sizes up to 16384");
        if (op.align_corners && op.half_pixel_centers)
          fail("align_corners and half_pixel_centers are both set");
        s.align_corners = op.align_corners;
        s.half_pixel_centers = op.half_pixel_centers;
        s.out = {p_.batch, v[0], v[1], s.in.c};
        set_output(s, op, {1, s.out.h, s.out.w, s.out.c});
        break;
      }
      case OpType::Mean: {
        const int x = activation_input(op, 0, "input");
        const int ax = const_input(op, 1, "axes");
        s.inputs = {x};
        s.in = nhwc_of(x, "input");
        auto axes = int_const(ax, "axes");
        for (auto& a : axes) a = a < 0 ? a + 4 : a;
        std::sort(axes.begin(), axes.end());
        if (axes != std::vector<int32_t>{1, 2}) fail("axes " + tname(ax) + ": only the mean over H and W (axes 1, 2) is supported");
        s.out = {p_.batch, 1, 1, s.in.c};
        set_output(s, op, op.keep_dims ? std::vector<int>{1, 1, 1, s.in.c} : std::vector<int>{1, s.in.c});
        break;
      }
      case OpType::FullyConnected: {
        const int x = activation_input(op, 0, "input");
        s.weights = const_input(op, 1, "weights");
        s.bias = const_input(op, 2, "bias", true);
        expect_float_const(s.weights, "weights");
        s.inputs = {x};
        const auto& w = t(s.weights).shape;
        if (w.size() != 2 || w[0] < 1 || w[1] < 1) fail("weights " + tname(s.weights) + ": expected (O, I)");
        const size_t per_image = count_of(std::vector<int>(t(x).shape.begin(), t(x).shape.end()));
        if (per_image % size_t(w[1]))
          fail("input " + tname(x) + " does not split into rows of " + std::to_string(w[1]) + " inputs");
        const int rows = int(per_image / size_t(w[1]));
        s.fc_rows = rows * p_.batch;
        s.fc_in = w[1];
        s.fc_out = w[0];
        s.act = op.activation;
        if (s.bias >= 0) expect_const_shape(s.bias, {w[0]}, "bias"), expect_float_const(s.bias, "bias");
        s.macs = (long long)s.fc_rows * s.fc_in * s.fc_out;
        // keep_num_dims false: (rows, O) for one image. The batch multiplies the rows, which
        // is the leading dim only when one image gives one row (as in the models).
        if (rows != 1) fail("input " + tname(x) + ": expected one row per image");
        set_output(s, op, {rows, w[0]});
        break;
      }
      case OpType::Reshape: {
        const int x = activation_input(op, 0, "input");
        s.inputs = {x};
        s.is_view = true;
        if (op.outputs.size() != 1) fail("expected 1 output");
        const int o = op.outputs[0];
        std::vector<int> want(t(o).shape.begin(), t(o).shape.end());
        const size_t n_in = count_of(std::vector<int>(t(x).shape.begin(), t(x).shape.end()));
        if (count_of(want) != n_in || want.empty() || want[0] != 1)
          fail("output " + tname(o) + ": expected " + std::to_string(n_in) +
               " elements with a leading batch dimension of 1, as the input " + tname(x) + " has");
        // A new-shape constant, where the file has one, must agree (-1 standing for the rest).
        if (op.inputs.size() > 1 && op.inputs[1] >= 0) {
          const int sc = const_input(op, 1, "shape");
          auto v = int_const(sc, "shape");
          if (v.size() != want.size()) fail("shape " + tname(sc) + " does not give the output " + tname(o));
          for (size_t k = 0; k < v.size(); ++k)
            if (v[k] != -1 && v[k] != want[k]) fail("shape " + tname(sc) + " does not give the output " + tname(o));
        }
        s.in = {p_.batch, 1, 1, int(n_in)};
        s.out = s.in;
        set_output(s, op, want);
        p_.tensors[size_t(o)].storage = p_.tensors[size_t(x)].storage;
        break;
      }
      case OpType::Concatenation: {
        if (op.inputs.empty()) fail("expected at least one input");
        if (op.activation != tflite::Activation::None) fail("a fused activation on CONCATENATION is not supported");
        std::vector<int> first;
        int axis = op.axis;
        for (size_t k = 0; k < op.inputs.size(); ++k) {
          const int x = activation_input(op, k, "input");
          s.inputs.push_back(x);
          std::vector<int> d(t(x).shape.begin(), t(x).shape.end());
          if (k == 0) {
            first = d;
            if (axis < 0) axis += int(d.size());
            if (axis < 1 || axis >= int(d.size()))
              fail("axis " + std::to_string(op.axis) + ": expected a non-batch axis of the " +
                   std::to_string(d.size()) + "-d inputs");
          }
          bool ok = d.size() == first.size();
          for (size_t j = 0; ok && j < d.size(); ++j) ok = int(j) == axis || d[j] == first[j];
          if (!ok) fail("input " + tname(x) + ": expected the shape of input 0 " + dims_str(first) +
                        " except along axis " + std::to_string(axis));
        }
        std::vector<int> out = first;
        out[size_t(axis)] = 0;
        for (int x : s.inputs) {
          out[size_t(axis)] += t(x).shape[size_t(axis)];
          s.concat_inner.push_back(count_of(std::vector<int>(t(x).shape.begin() + axis, t(x).shape.end())));
        }
        s.concat_outer = size_t(p_.batch) * count_of(std::vector<int>(first.begin() + 1, first.begin() + axis));
        set_output(s, op, out);
        break;
      }
    }
    push(std::move(s));
  }

  // Folds ADD and PRELU into the epilogue of the conv / depthwise / FC that feeds them, then
  // renumbers the steps and their tensors' producers and consumers.
  void fuse() {
    std::vector<bool> gone(p_.steps.size(), false);
    for (size_t k = 0; k < p_.steps.size(); ++k) {
      if (gone[k] || !p_.steps[k].folded_ops.empty()) continue;
      const OpType t = p_.steps[k].type;
      if (t != OpType::Conv2D && t != OpType::DepthwiseConv2D && t != OpType::FullyConnected) continue;
      // The fused step runs where its last folded op ran: every input of the conv is computed
      // by then, the residual too, and the intermediates had no other reader.
      size_t at = k;
      auto next_reader = [&](int tensor) {
        const auto& c = p_.tensors[size_t(tensor)].consumers;
        return c.size() == 1 && !p_.tensors[size_t(tensor)].graph_output ? c[0] : -1;
      };
      int r = next_reader(p_.steps[at].output);
      if (r >= 0 && !gone[size_t(r)] && p_.steps[size_t(r)].type == OpType::Add) {
        const Step& a = p_.steps[size_t(r)];
        const int out = p_.steps[at].output;
        const int other = a.inputs[0] == out ? a.inputs[1] : a.inputs[0];
        if (other != out) {
          Step s = std::move(p_.steps[at]);
          s.residual = other;
          s.inputs.push_back(other);
          s.post_act = a.act;
          s.folded_ops.push_back(a.op);
          s.output = a.output;
          gone[at] = true;
          at = size_t(r);
          p_.steps[at] = std::move(s);
        }
      }
      r = next_reader(p_.steps[at].output);
      if (r >= 0 && !gone[size_t(r)] && p_.steps[size_t(r)].type == OpType::PRelu) {
        Step s = std::move(p_.steps[at]);
        const Step& pr = p_.steps[size_t(r)];
        s.prelu = pr.weights;
        s.folded_ops.push_back(pr.op);
        s.output = pr.output;
        gone[at] = true;
        at = size_t(r);
        p_.steps[at] = std::move(s);
      }
    }
    std::vector<Step> kept;
    for (size_t k = 0; k < p_.steps.size(); ++k)
      if (!gone[k]) kept.push_back(std::move(p_.steps[k]));
    p_.steps = std::move(kept);
    for (auto& tp : p_.tensors) tp.producer = -1, tp.consumers.clear();
    for (size_t k = 0; k < p_.steps.size(); ++k) {
      for (int i : p_.steps[k].inputs) p_.tensors[size_t(i)].consumers.push_back(int(k));
      p_.tensors[size_t(p_.steps[k].output)].producer = int(k);
    }
    p_.fused = true;
  }

  // Element-wise ops see their tensor as (N·rows, 1, 1, C) with C the last dimension.
  void flat_shape(Step& s, int x) {
    const auto& d = t(x).shape;
    if (d.empty()) fail("input " + tname(x) + ": expected at least 1 dimension");
    const int c = d.back();
    const size_t rows = count_of(std::vector<int>(d.begin(), d.end())) / size_t(std::max(c, 1));
    s.in = {int(rows * size_t(p_.batch)), 1, 1, c};
    s.out = s.in;
  }

  // Liveness: a buffer (a storage, shared by a tensor and the RESHAPE views of it) lives from
  // the step that writes it to the last step that reads it or any of its views; graph inputs
  // from the start, graph outputs to the end. Buffers are placed first-fit, in step order,
  // into the gaps the dead ones left, so an output never overlaps an input of its own step.
  void plan_arena() {
    const int n_steps = int(p_.steps.size());
    std::map<int, std::pair<int, int>> life;  // storage -> [first step, last step]
    auto touch = [&](int tensor, int step) {
      const int st = p_.tensors[size_t(tensor)].storage;
      auto [it, fresh] = life.try_emplace(st, step, step);
      if (!fresh) it->second.first = std::min(it->second.first, step),
                  it->second.second = std::max(it->second.second, step);
    };
    touch(p_.input, -1);
    for (int k = 0; k < n_steps; ++k) {
      for (int i : p_.steps[size_t(k)].inputs) touch(i, k);
      touch(p_.steps[size_t(k)].output, k);
    }
    for (int o : p_.outputs) touch(o, n_steps);
    std::vector<std::pair<size_t, size_t>> used;  // live [offset, end), sorted
    std::map<int, size_t> offset_of;
    for (int k = -1; k <= n_steps; ++k) {
      // Free what died before step k (its last reader was an earlier step).
      for (auto& [st, range] : life)
        if (range.second == k - 1 && offset_of.count(st) && k - 1 < n_steps) {
          const size_t off = offset_of[st];
          used.erase(std::remove_if(used.begin(), used.end(), [&](auto& u) { return u.first == off; }),
                     used.end());
        }
      for (auto& [st, range] : life) {
        if (range.first != k || offset_of.count(st)) continue;
        const size_t need = round_up(std::max<size_t>(p_.tensors[size_t(st)].count, 1), kArenaAlign);
        size_t at = 0;
        for (auto& u : used) {
          if (u.first >= at + need) break;
          at = std::max(at, round_up(u.second, kArenaAlign));
        }
        offset_of[st] = at;
        used.emplace_back(at, at + need);
        std::sort(used.begin(), used.end());
        p_.arena_floats = std::max(p_.arena_floats, at + need);
      }
    }
    // Activations no step touches (the file's unused ones, folded intermediates) get none.
    for (auto& tp : p_.tensors) {
      if (!tp.activation || tp.storage < 0) continue;
      if (offset_of.count(tp.storage)) tp.offset = offset_of[tp.storage];
      else tp.storage = -1;
    }
  }
};

}  // namespace

std::string op_label(const tflite::Model& m, int op) {
  if (op < 0 || op >= int(m.ops.size())) return "op " + std::to_string(op);
  return "op " + std::to_string(op) + " (" + tflite::op_name(m.ops[size_t(op)].type) + ")";
}

long long GraphPlan::macs() const {
  long long s = 0;
  for (const auto& st : steps) s += st.macs;
  return s;
}

GraphPlan plan_graph(const tflite::Model& m, int batch, PlanOptions opt) {
  return Planner(m, batch).run(opt);
}

}  // namespace haptic::detector
