#pragma once
// A host-side n-dimensional array of one dtype, as read from and written to npy/npz,
// safetensors and checkpoints. Row-major (C order). Conversions are explicit.
#include "model/io/huge_pages.h"

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace haptic {

// Every error caused by a file or value a user gave us; its message names the file, the field
// and what was expected.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class DType { F32, F64, F16, BF16, I64, I32, I16, I8, U8, Bool, U32 };

size_t dtype_size(DType t);
const char* dtype_name(DType t);  // "float32", "int64", ...

// "(8, 3, 256, 256)"; a 1-D shape as Python writes it, "(4,)".
std::string shape_str(const std::vector<int64_t>& shape);

// The element count of a shape read from a file, refusing (InputError naming `where`) one whose
// non-zero dims multiply past 2^40 elements.
int64_t checked_numel(const std::vector<int64_t>& shape, const std::string& where);

struct Array {
  DType dtype = DType::F32;
  std::vector<int64_t> shape;
  ByteBuffer bytes;  // numel() * dtype_size(dtype)

  int64_t numel() const;
  int64_t dim(int i) const { return shape.at(i < 0 ? shape.size() + i : i); }
  std::string shape_str() const { return haptic::shape_str(shape); }

  // Element-wise conversions from any numeric dtype.
  std::vector<float> to_f32() const;
  void to_f32(float* out) const;  // numel() floats, into memory the caller owns
  std::vector<double> to_f64() const;
  std::vector<int64_t> to_i64() const;

  template <class T>
  const T* data() const { return reinterpret_cast<const T*>(bytes.data()); }
  template <class T>
  T* data() { return reinterpret_cast<T*>(bytes.data()); }

  static Array f32(std::vector<int64_t> shape, const std::vector<float>& values);
  static Array f64(std::vector<int64_t> shape, const std::vector<double>& values);
  static Array i64(std::vector<int64_t> shape, const std::vector<int64_t>& values);
  static Array boolean(std::vector<int64_t> shape, const std::vector<bool>& values);
  // Same values in another dtype (F32 <-> F16 rounds to nearest even).
  Array cast(DType to) const;
};

using ArrayMap = std::map<std::string, Array>;

float half_to_float(uint16_t h);
uint16_t float_to_half(float f);
float bf16_to_float(uint16_t h);

}  // namespace haptic
