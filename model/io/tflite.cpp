#include "model/io/tflite.h"

#include "model/io/tflite_schema_generated.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <optional>

namespace haptic::tflite {

namespace {

// A file larger than this is no detector model (the largest of the four is 5.5 MB); it bounds
// what the verifier and the copies below may be asked to touch.
constexpr size_t kMaxFileBytes = 256u << 20;
// Bounds on what one model may declare, far above the four models (≤ 400 tensors, ≤ 300 ops,
// 3 MB activations) yet small enough that no count or product below can overflow.
constexpr size_t kMaxTensors = 1u << 16, kMaxOps = 1u << 16, kMaxRank = 6;
constexpr int64_t kMaxDim = 1 << 20, kMaxNumel = int64_t(1) << 28;

namespace fb = haptic::tflite::fb;

struct OpSpec {
  int code;
  OpType type;
  const char* name;
  int min_inputs, max_inputs;
  fb::BuiltinOptions options;  // NONE: the op takes none (any present is refused)
  bool options_optional = false;  // converters leave these out (RESHAPE's shape is an input)
};
// The allow-list: exactly the operators of the four MediaPipe Hands graphs, plus DEQUANTIZE,
// which the reader folds into its constant.
constexpr int kDequantize = 6;
const OpSpec kOps[] = {
    {0, OpType::Add, "ADD", 2, 2, fb::BuiltinOptions::AddOptions},
    {2, OpType::Concatenation, "CONCATENATION", 1, 64, fb::BuiltinOptions::ConcatenationOptions},
    {3, OpType::Conv2D, "CONV_2D", 3, 3, fb::BuiltinOptions::Conv2DOptions},
    {4, OpType::DepthwiseConv2D, "DEPTHWISE_CONV_2D", 3, 3,
     fb::BuiltinOptions::DepthwiseConv2DOptions},
    {9, OpType::FullyConnected, "FULLY_CONNECTED", 3, 3, fb::BuiltinOptions::FullyConnectedOptions},
    {14, OpType::Logistic, "LOGISTIC", 1, 1, fb::BuiltinOptions::NONE},
    {17, OpType::MaxPool2D, "MAX_POOL_2D", 1, 1, fb::BuiltinOptions::Pool2DOptions},
    {22, OpType::Reshape, "RESHAPE", 1, 2, fb::BuiltinOptions::ReshapeOptions, true},
    {23, OpType::ResizeBilinear, "RESIZE_BILINEAR", 2, 2, fb::BuiltinOptions::ResizeBilinearOptions},
    {34, OpType::Pad, "PAD", 2, 2, fb::BuiltinOptions::PadOptions, true},
    {40, OpType::Mean, "MEAN", 2, 2, fb::BuiltinOptions::ReducerOptions},
    {54, OpType::PRelu, "PRELU", 2, 2, fb::BuiltinOptions::NONE},
};

const OpSpec* find_op(int code) {
  for (const OpSpec& s : kOps)
    if (s.code == code) return &s;
  return nullptr;
}

const char* type_name(fb::TensorType t) {
  const char* n = fb::EnumNameTensorType(t);
  return n && *n ? n : "unknown";
}

class Reader {
 public:
  Reader(const uint8_t* data, size_t size, std::string where)
      : data_(data), size_(size), where_(std::move(where)) {}

  Model read() {
    verify();
    const fb::Model* m = fb::GetModel(data_);
    if (m->version() != 3)
      fail("schema version " + std::to_string(m->version()) + ", expected 3");
    if (!m->subgraphs() || m->subgraphs()->size() != 1)
      fail("has " + std::to_string(m->subgraphs() ? m->subgraphs()->size() : 0) +
           " subgraphs, expected exactly 1 (no control flow)");
    Model out;
    out.where = where_;
    if (m->description()) out.description = m->description()->str();
    const fb::SubGraph* g = m->subgraphs()->Get(0);
    read_codes(m);
    read_tensors(m, g, out);
    read_ops(g, out);
    read_io(g, out);
    check_order(out);
    return out;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(where_ + ": " + what);
  }

  void verify() {
    if (size_ < 8 || size_ > kMaxFileBytes)
      fail("is " + std::to_string(size_) + " bytes; a TFLite model is between 8 bytes and " +
           std::to_string(kMaxFileBytes >> 20) + " MiB");
    if (!flatbuffers::BufferHasIdentifier(data_, fb::ModelIdentifier()))
      fail("not a TFLite model (no 'TFL3' identifier at byte 4)");
    // Every offset, vector length and string of the tables named in the schema is checked here
    // against the buffer, so the accessors below never read outside it.
    flatbuffers::Verifier v(data_, size_, /*max_depth=*/32, /*max_tables=*/1u << 20);
    if (!fb::VerifyModelBuffer(v))
      fail("the flatbuffer is damaged (an offset, size or string runs outside the file)");
  }

  void read_codes(const fb::Model* m) {
    if (!m->operator_codes() || m->operator_codes()->size() == 0)
      fail("declares no operator codes");
    for (size_t i = 0; i < m->operator_codes()->size(); ++i) {
      const fb::OperatorCode* c = m->operator_codes()->Get(i);
      if (c->custom_code())
        fail("operator code " + std::to_string(i) + " is the custom operator '" +
             c->custom_code()->str() + "'; only builtin operators are supported");
      // TFLite reads the larger of the two fields (the old byte one caps at 127).
      codes_.push_back(std::max<int>(c->deprecated_builtin_code(), c->builtin_code()));
    }
  }

  void read_tensors(const fb::Model* m, const fb::SubGraph* g, Model& out) {
    if (!g->tensors()) fail("the subgraph has no tensors");
    const auto* ts = g->tensors();
    if (ts->size() > kMaxTensors)
      fail("declares " + std::to_string(ts->size()) + " tensors, more than " +
           std::to_string(kMaxTensors));
    const size_t nbuf = m->buffers() ? m->buffers()->size() : 0;
    out.tensors.resize(ts->size());
    f16_const_.assign(ts->size(), false);
    for (size_t i = 0; i < ts->size(); ++i) {
      const fb::Tensor* t = ts->Get(i);
      Tensor& o = out.tensors[i];
      o.name = t->name() ? t->name()->str() : "";
      const std::string at = "tensor " + std::to_string(i) + " ('" + o.name + "')";
      if (!t->shape()) fail(at + " has no shape");
      if (t->shape()->size() > kMaxRank)
        fail(at + " has rank " + std::to_string(t->shape()->size()) + ", at most " +
             std::to_string(kMaxRank) + " supported");
      int64_t numel = 1;
      for (int32_t d : *t->shape()) {
        if (d < 1 || d > kMaxDim)
          fail(at + " has dimension " + std::to_string(d) + ", expected 1.." +
               std::to_string(kMaxDim));
        numel *= d;
        if (numel > kMaxNumel) fail(at + " has more than 2^28 elements");
        o.shape.push_back(d);
      }
      if (const auto* q = t->quantization();
          q && ((q->scale() && q->scale()->size()) || (q->zero_point() && q->zero_point()->size()) ||
                q->details_type() != fb::QuantizationDetails::NONE))
        fail(at + " is quantized; only float models are supported");
      if (t->sparsity()) fail(at + " is sparse; only dense tensors are supported");
      if (t->is_variable()) fail(at + " is a variable; only inference graphs are supported");
      const fb::TensorType type = t->type();
      if (type != fb::TensorType::FLOAT32 && type != fb::TensorType::FLOAT16 &&
          type != fb::TensorType::INT32)
        fail(at + " has type " + type_name(type) + ", expected FLOAT32, FLOAT16 or INT32");
      if (t->buffer() >= nbuf)
        fail(at + " refers to buffer " + std::to_string(t->buffer()) + " of " +
             std::to_string(nbuf));
      const fb::Buffer* b = m->buffers()->Get(t->buffer());
      if (b->offset() > 1 || b->size() > 1)
        fail(at + " keeps its data outside the flatbuffer (offset " +
             std::to_string(b->offset()) + "); such >2 GB models are not supported");
      const size_t have = b->data() ? b->data()->size() : 0;
      if (have == 0) {
        if (type != fb::TensorType::FLOAT32)
          fail(at + " is a " + type_name(type) + " tensor without data; activations must be FLOAT32");
        o.kind = Tensor::Kind::Activation;
        continue;
      }
      const size_t elem = type == fb::TensorType::FLOAT16 ? 2 : 4;
      if (have != size_t(numel) * elem)
        fail(at + " has " + std::to_string(have) + " bytes of data, its shape " +
             shape_text(o.shape) + " of " + type_name(type) + " needs " +
             std::to_string(size_t(numel) * elem));
      const uint8_t* p = b->data()->data();
      if (type == fb::TensorType::FLOAT16) {
        o.kind = Tensor::Kind::ConstF16;
        o.f16.resize(numel);
        std::memcpy(o.f16.data(), p, have);
        f16_const_[i] = true;
      } else if (type == fb::TensorType::FLOAT32) {
        o.kind = Tensor::Kind::ConstF32;
        o.f32.resize(numel);
        std::memcpy(o.f32.data(), p, have);
      } else {
        o.kind = Tensor::Kind::ConstI32;
        o.i32.resize(numel);
        std::memcpy(o.i32.data(), p, have);
      }
    }
  }

  static std::string shape_text(const std::vector<int32_t>& s) {
    std::string r = "[";
    for (size_t i = 0; i < s.size(); ++i) r += (i ? "," : "") + std::to_string(s[i]);
    return r + "]";
  }

  int tensor_ref(int32_t idx, size_t ntensors, const std::string& at, bool optional) const {
    if (idx == -1 && optional) return -1;
    if (idx < 0 || size_t(idx) >= ntensors)
      fail(at + " refers to tensor " + std::to_string(idx) + " of " + std::to_string(ntensors));
    return idx;
  }

  static Activation activation(fb::ActivationFunctionType a, bool& ok) {
    ok = true;
    switch (a) {
      case fb::ActivationFunctionType::NONE: return Activation::None;
      case fb::ActivationFunctionType::RELU: return Activation::Relu;
      case fb::ActivationFunctionType::RELU6: return Activation::Relu6;
      default: ok = false; return Activation::None;
    }
  }

  void read_ops(const fb::SubGraph* g, Model& out) {
    if (!g->operators() || g->operators()->size() == 0) fail("the subgraph has no operators");
    if (g->operators()->size() > kMaxOps)
      fail("declares " + std::to_string(g->operators()->size()) + " operators, more than " +
           std::to_string(kMaxOps));
    const size_t nt = out.tensors.size();
    std::vector<bool> dequantized(nt, false);
    for (size_t i = 0; i < g->operators()->size(); ++i) {
      const fb::Operator* op = g->operators()->Get(i);
      std::string at = "operator " + std::to_string(i);
      if (op->opcode_index() >= codes_.size())
        fail(at + " uses operator code " + std::to_string(op->opcode_index()) + " of " +
             std::to_string(codes_.size()));
      const int code = codes_[op->opcode_index()];
      if (op->custom_options() || op->large_custom_options_size() > 0 ||
          op->builtin_options_2_type() != fb::BuiltinOptions2::NONE)
        fail(at + " carries custom or second-union options, which no supported operator takes");
      if ((op->intermediates() && op->intermediates()->size()) ||
          (op->mutating_variable_inputs() && op->mutating_variable_inputs()->size()))
        fail(at + " has intermediate or mutating tensors, which no supported operator takes");
      const size_t nin = op->inputs() ? op->inputs()->size() : 0;
      const size_t nout = op->outputs() ? op->outputs()->size() : 0;
      if (code == kDequantize) {
        at += " (DEQUANTIZE)";
        if (nin != 1 || nout != 1) fail(at + " must have 1 input and 1 output");
        if (op->builtin_options_type() != fb::BuiltinOptions::NONE &&
            op->builtin_options_type() != fb::BuiltinOptions::DequantizeOptions)
          fail(at + " has options of another operator");
        fold_dequantize(op, nt, at, out, dequantized);
        continue;
      }
      const OpSpec* spec = find_op(code);
      if (!spec)
        fail(at + " is builtin operator " + std::to_string(code) + " ('" +
             fb_builtin_name(code) + "'), which the detector graphs do not use; supported: "
             "ADD, CONCATENATION, CONV_2D, DEPTHWISE_CONV_2D, DEQUANTIZE, FULLY_CONNECTED, "
             "LOGISTIC, MAX_POOL_2D, MEAN, PAD, PRELU, RESHAPE, RESIZE_BILINEAR");
      at += std::string(" (") + spec->name + ")";
      if (int(nin) < spec->min_inputs || int(nin) > spec->max_inputs || nout != 1)
        fail(at + " has " + std::to_string(nin) + " inputs and " + std::to_string(nout) +
             " outputs, expected " + std::to_string(spec->min_inputs) +
             (spec->max_inputs != spec->min_inputs ? ".." + std::to_string(spec->max_inputs) : "") +
             " inputs and 1 output");
      const fb::BuiltinOptions given = op->builtin_options_type();
      if (spec->options == fb::BuiltinOptions::NONE) {
        if (given != fb::BuiltinOptions::NONE) fail(at + " has options, but the operator takes none");
      } else if (given != spec->options &&
                 !(spec->options_optional && given == fb::BuiltinOptions::NONE)) {
        fail(at + " lacks its options table (or has another operator's)");
      }
      // The union's type and table travel separately: a type without its table is damage.
      if (given != fb::BuiltinOptions::NONE && !op->builtin_options())
        fail(at + " names an options table that is absent");
      Op o;
      o.type = spec->type;
      // Optional inputs: the bias of a convolution or fully connected layer.
      const bool bias_optional = spec->type == OpType::Conv2D ||
                                 spec->type == OpType::DepthwiseConv2D ||
                                 spec->type == OpType::FullyConnected;
      for (size_t k = 0; k < nin; ++k)
        o.inputs.push_back(tensor_ref(op->inputs()->Get(k), nt,
                                      at + " input " + std::to_string(k), bias_optional && k == 2));
      o.outputs.push_back(tensor_ref(op->outputs()->Get(0), nt, at + " output", false));
      read_options(op, spec->type, at, o);
      out.ops.push_back(std::move(o));
    }
    // A FLOAT16 constant that no DEQUANTIZE widened would reach an operator as half floats,
    // which no supported operator takes.
    for (const Op& o : out.ops)
      for (int t : o.inputs)
        if (t >= 0 && f16_const_[t] && !dequantized[t])
          fail("tensor " + std::to_string(t) + " ('" + out.tensors[t].name +
               "') is FLOAT16 and feeds an operator directly; only DEQUANTIZE may read FLOAT16");
  }

  static std::string fb_builtin_name(int code) {
    if (code < int(fb::BuiltinOperator::MIN) || code > int(fb::BuiltinOperator::MAX)) return "?";
    const char* n = fb::EnumNameBuiltinOperator(static_cast<fb::BuiltinOperator>(code));
    return n && *n ? n : "?";
  }

  // DEQUANTIZE of a float16 constant: its output becomes that constant (kept as halves), so the
  // graph holds no DEQUANTIZE at all.
  void fold_dequantize(const fb::Operator* op, size_t nt, const std::string& at, Model& out,
                       std::vector<bool>& dequantized) {
    const int src = tensor_ref(op->inputs()->Get(0), nt, at + " input", false);
    const int dst = tensor_ref(op->outputs()->Get(0), nt, at + " output", false);
    Tensor& s = out.tensors[src];
    Tensor& d = out.tensors[dst];
    if (s.kind != Tensor::Kind::ConstF16)
      fail(at + " reads tensor " + std::to_string(src) + " ('" + s.name +
           "'), which is not a FLOAT16 constant; only weight dequantization is supported");
    if (d.kind != Tensor::Kind::Activation)
      fail(at + " writes tensor " + std::to_string(dst) + ", which already holds data");
    if (d.shape != s.shape)
      fail(at + " changes the shape " + shape_text(s.shape) + " to " + shape_text(d.shape));
    if (dequantized[dst]) fail(at + " writes tensor " + std::to_string(dst) + " a second time");
    d.kind = Tensor::Kind::ConstF16;
    d.f16 = s.f16;  // a constant may feed several DEQUANTIZEs; copy, the source stays intact
    f16_const_[dst] = true;
    dequantized[dst] = true;
  }

  void read_options(const fb::Operator* op, OpType type, const std::string& at, Op& o) const {
    bool ok = true;
    auto stride = [&](int s, const char* which) {
      if (s < 1 || s > 16)
        fail(at + " has " + which + " " + std::to_string(s) + ", expected 1..16");
      return s;
    };
    auto padding = [&](fb::Padding p) {
      if (p != fb::Padding::SAME && p != fb::Padding::VALID) fail(at + " has an unknown padding");
      return p == fb::Padding::SAME ? Padding::Same : Padding::Valid;
    };
    switch (type) {
      case OpType::Conv2D: {
        const auto* x = op->builtin_options_as_Conv2DOptions();
        if (x->dilation_h_factor() != 1 || x->dilation_w_factor() != 1)
          fail(at + " is dilated; only dilation 1 is supported");
        o.padding = padding(x->padding());
        o.stride_h = stride(x->stride_h(), "stride_h");
        o.stride_w = stride(x->stride_w(), "stride_w");
        o.activation = activation(x->fused_activation_function(), ok);
        break;
      }
      case OpType::DepthwiseConv2D: {
        const auto* x = op->builtin_options_as_DepthwiseConv2DOptions();
        if (x->dilation_h_factor() != 1 || x->dilation_w_factor() != 1)
          fail(at + " is dilated; only dilation 1 is supported");
        o.padding = padding(x->padding());
        o.stride_h = stride(x->stride_h(), "stride_h");
        o.stride_w = stride(x->stride_w(), "stride_w");
        o.depth_multiplier = x->depth_multiplier();
        o.activation = activation(x->fused_activation_function(), ok);
        break;
      }
      case OpType::MaxPool2D: {
        const auto* x = op->builtin_options_as_Pool2DOptions();
        o.padding = padding(x->padding());
        o.stride_h = stride(x->stride_h(), "stride_h");
        o.stride_w = stride(x->stride_w(), "stride_w");
        o.filter_h = stride(x->filter_height(), "filter_height");
        o.filter_w = stride(x->filter_width(), "filter_width");
        o.activation = activation(x->fused_activation_function(), ok);
        break;
      }
      case OpType::FullyConnected: {
        const auto* x = op->builtin_options_as_FullyConnectedOptions();
        if (x->weights_format() != 0) fail(at + " uses shuffled int8 weights");
        if (x->keep_num_dims()) fail(at + " keeps its input's dimensions (keep_num_dims)");
        o.activation = activation(x->fused_activation_function(), ok);
        break;
      }
      case OpType::Concatenation: {
        const auto* x = op->builtin_options_as_ConcatenationOptions();
        o.axis = x->axis();
        o.activation = activation(x->fused_activation_function(), ok);
        break;
      }
      case OpType::Add:
        o.activation = activation(op->builtin_options_as_AddOptions()->fused_activation_function(), ok);
        break;
      case OpType::ResizeBilinear: {
        const auto* x = op->builtin_options_as_ResizeBilinearOptions();
        o.align_corners = x->align_corners();
        o.half_pixel_centers = x->half_pixel_centers();
        if (o.align_corners && o.half_pixel_centers)
          fail(at + " sets both align_corners and half_pixel_centers");
        break;
      }
      case OpType::Mean:
        o.keep_dims = op->builtin_options_as_ReducerOptions()->keep_dims();
        break;
      case OpType::Reshape:
      case OpType::Pad:
      case OpType::Logistic:
      case OpType::PRelu:
        break;
    }
    if (!ok) fail(at + " has a fused activation other than NONE, RELU or RELU6");
  }

  void read_io(const fb::SubGraph* g, Model& out) const {
    const size_t nt = out.tensors.size();
    if (!g->inputs() || g->inputs()->size() == 0) fail("the subgraph declares no inputs");
    if (!g->outputs() || g->outputs()->size() == 0) fail("the subgraph declares no outputs");
    for (size_t k = 0; k < g->inputs()->size(); ++k) {
      const int t = tensor_ref(g->inputs()->Get(k), nt, "subgraph input " + std::to_string(k), false);
      if (out.tensors[t].is_const())
        fail("subgraph input " + std::to_string(k) + " ('" + out.tensors[t].name +
             "') is a constant");
      out.inputs.push_back(t);
    }
    for (size_t k = 0; k < g->outputs()->size(); ++k)
      out.outputs.push_back(
          tensor_ref(g->outputs()->Get(k), nt, "subgraph output " + std::to_string(k), false));
  }

  // Execution order as the file gives it: each operator reads only constants, graph inputs and
  // what earlier operators wrote, and each activation is written exactly once.
  void check_order(const Model& m) const {
    std::vector<bool> ready(m.tensors.size(), false);
    for (size_t t = 0; t < m.tensors.size(); ++t) ready[t] = m.tensors[t].is_const();
    for (int t : m.inputs) ready[t] = true;
    for (size_t i = 0; i < m.ops.size(); ++i) {
      const Op& o = m.ops[i];
      const std::string at =
          "operator " + std::to_string(i) + " (" + op_name(o.type) + ", after DEQUANTIZE folding)";
      for (int t : o.inputs)
        if (t >= 0 && !ready[t])
          fail(at + " reads tensor " + std::to_string(t) + " ('" + m.tensors[t].name +
               "') before any operator writes it");
      for (int t : o.outputs) {
        if (ready[t])
          fail(at + " writes tensor " + std::to_string(t) + " ('" + m.tensors[t].name +
               "'), which is a constant, a graph input or already written");
        ready[t] = true;
      }
    }
    for (int t : m.outputs)
      if (!ready[t] || m.tensors[t].is_const())
        fail("subgraph output tensor " + std::to_string(t) + " ('" + m.tensors[t].name +
             "') is never computed");
  }

  const uint8_t* data_;
  size_t size_;
  std::string where_;
  std::vector<int> codes_;
  std::vector<bool> f16_const_;
};

int find_named(const Model& m, const std::vector<int>& list, const std::string& name,
               const char* what) {
  for (int t : list)
    if (m.tensors[t].name == name) return t;
  std::string have;
  for (int t : list) have += (have.empty() ? "'" : ", '") + m.tensors[t].name + "'";
  throw InputError(m.where + ": the graph has no " + what + " '" + name + "' (it has " + have + ")");
}

}  // namespace

const char* op_name(OpType t) {
  for (const OpSpec& s : kOps)
    if (s.type == t) return s.name;
  return "?";
}

int64_t Tensor::numel() const {
  int64_t n = 1;
  for (int32_t d : shape) n *= d;
  return n;
}

std::vector<float> Tensor::values_f32() const {
  switch (kind) {
    case Kind::ConstF32: return f32;
    case Kind::ConstF16: {
      std::vector<float> v(f16.size());
      for (size_t i = 0; i < f16.size(); ++i) v[i] = half_to_float(f16[i]);
      return v;
    }
    default:
      throw std::logic_error("tensor '" + name + "' holds no float constant");
  }
}

int Model::input_index(const std::string& name) const {
  return find_named(*this, inputs, name, "input");
}
int Model::output_index(const std::string& name) const {
  return find_named(*this, outputs, name, "output");
}

Model parse_tflite(const void* data, size_t size, const std::string& where) {
  // The verifier checks alignment relative to the buffer's start, and the accessors assume an
  // aligned start: give them one whatever the caller's pointer is.
  std::unique_ptr<uint64_t[]> aligned(new uint64_t[(size + 7) / 8 + 1]);
  if (size) std::memcpy(aligned.get(), data, size);
  return Reader(reinterpret_cast<const uint8_t*>(aligned.get()), size, where).read();
}

Model read_tflite(const std::string& path) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) throw InputError(path + ": cannot open the model file (" + std::strerror(errno) + ")");
  const std::streamoff n = f.tellg();
  if (n < 0 || size_t(n) > kMaxFileBytes)
    throw InputError(path + ": is " + std::to_string(n) + " bytes; a TFLite model is at most " +
                     std::to_string(kMaxFileBytes >> 20) + " MiB");
  std::unique_ptr<uint64_t[]> buf(new uint64_t[size_t(n) / 8 + 1]);
  f.seekg(0);
  if (!f.read(reinterpret_cast<char*>(buf.get()), n))
    throw InputError(path + ": cannot read the model file");
  return Reader(reinterpret_cast<const uint8_t*>(buf.get()), size_t(n), path).read();
}

}  // namespace haptic::tflite
