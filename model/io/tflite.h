#pragma once
// TFLite flatbuffers (schema v3) as the MediaPipe Hands models use them: one subgraph of float32
// NHWC activations whose weights are float16 constants behind DEQUANTIZE. The reader accepts an
// allow-list of operators and options (exactly those of the four models), checks every offset,
// size, shape and index against the file, folds each DEQUANTIZE into its constant and refuses
// anything else with an InputError naming the file, the operator or tensor and what was expected.
#include "model/io/array.h"

#include <cstdint>
#include <string>
#include <vector>

namespace haptic::tflite {

enum class OpType {
  Conv2D,
  DepthwiseConv2D,
  Add,
  MaxPool2D,
  Pad,
  ResizeBilinear,
  Mean,
  FullyConnected,
  Logistic,
  Reshape,
  Concatenation,
  PRelu,
};
const char* op_name(OpType t);  // "CONV_2D", ... as TFLite names them

enum class Activation { None, Relu, Relu6 };
enum class Padding { Same, Valid };

// A tensor of the graph. Activations (inputs, outputs, intermediates) are float32 and carry no
// data; constants carry theirs, widened or kept as the file stores them:
//   float16 weights (the DEQUANTIZE already folded): `f16` holds the raw halves;
//   float32 constants: `f32`;  int32 constants (PAD paddings, MEAN axes, RESHAPE shape): `i32`.
struct Tensor {
  enum class Kind { Activation, ConstF16, ConstF32, ConstI32 };
  std::string name;
  std::vector<int32_t> shape;
  Kind kind = Kind::Activation;
  std::vector<uint16_t> f16;
  std::vector<float> f32;
  std::vector<int32_t> i32;

  bool is_const() const { return kind != Kind::Activation; }
  int64_t numel() const;
  // The constant's values as float32 (halves widened); throws for activations and int32.
  std::vector<float> values_f32() const;
};

// One operator. Tensor indices refer to Model::tensors; an absent optional input (a conv
// without bias) is -1. Layouts as TFLite stores them:
//   CONV_2D filter (O, KH, KW, I); DEPTHWISE_CONV_2D filter (1, KH, KW, C·multiplier);
//   FULLY_CONNECTED weights (O, I); PRELU alpha broadcast against the input's trailing dims.
struct Op {
  OpType type{};
  std::vector<int> inputs, outputs;
  // CONV_2D, DEPTHWISE_CONV_2D, MAX_POOL_2D
  Padding padding = Padding::Valid;
  int stride_h = 1, stride_w = 1;
  int filter_h = 0, filter_w = 0;  // MAX_POOL_2D only (convs take it from the filter)
  int depth_multiplier = 1;        // DEPTHWISE_CONV_2D
  // CONV_2D, DEPTHWISE_CONV_2D, ADD, MAX_POOL_2D, FULLY_CONNECTED, CONCATENATION
  Activation activation = Activation::None;
  // RESIZE_BILINEAR
  bool align_corners = false, half_pixel_centers = false;
  // CONCATENATION
  int axis = 0;
  // MEAN
  bool keep_dims = false;
  // FULLY_CONNECTED: the input flattened to (rows, in) whatever its rank; keep_num_dims false.
};

struct Model {
  std::string where;        // the file, for messages
  std::string description;  // the file's description string ("MLIR Converted.")
  std::vector<Tensor> tensors;
  std::vector<Op> ops;      // in execution order: every input is a constant, a graph input or
                            // an output of an earlier op
  std::vector<int> inputs, outputs;

  const Tensor& tensor(int i) const { return tensors.at(static_cast<size_t>(i)); }
  // The index of the graph input or output called `name` ("input_1", "Identity_2"); throws an
  // InputError naming the file when there is none.
  int input_index(const std::string& name) const;
  int output_index(const std::string& name) const;
};

Model read_tflite(const std::string& path);
// The same from memory; `where` names the source in messages.
Model parse_tflite(const void* data, size_t size, const std::string& where);

}  // namespace haptic::tflite
