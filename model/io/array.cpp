#include "model/io/array.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

namespace haptic {

size_t dtype_size(DType t) {
  switch (t) {
    case DType::F64: case DType::I64: return 8;
    case DType::F32: case DType::I32: case DType::U32: return 4;
    case DType::F16: case DType::BF16: case DType::I16: return 2;
    case DType::I8: case DType::U8: case DType::Bool: return 1;
  }
  return 0;
}

const char* dtype_name(DType t) {
  switch (t) {
    case DType::F32: return "float32";
    case DType::F64: return "float64";
    case DType::F16: return "float16";
    case DType::BF16: return "bfloat16";
    case DType::I64: return "int64";
    case DType::I32: return "int32";
    case DType::I16: return "int16";
    case DType::I8: return "int8";
    case DType::U8: return "uint8";
    case DType::Bool: return "bool";
    case DType::U32: return "uint32";
  }
  return "?";
}

int64_t Array::numel() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

// The other dims are bounded even when one is 0: strides are products of them, and an empty
// (0, 2^40, 2^40) array would overflow those.
int64_t checked_numel(const std::vector<int64_t>& shape, const std::string& where) {
  int64_t nonzero = 1;
  bool empty = false;
  for (int64_t dim : shape) {
    if (dim == 0) {
      empty = true;
      continue;
    }
    if (nonzero > (int64_t{1} << 40) / dim) throw InputError(where + ": shape is implausibly large");
    nonzero *= dim;
  }
  return empty ? 0 : nonzero;
}

std::string shape_str(const std::vector<int64_t>& shape) {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(shape[i]);
  }
  if (shape.size() == 1) s += ",";
  return s + ")";
}

float half_to_float(uint16_t h) {
  uint32_t sign = (h & 0x8000u) << 16, exp = (h >> 10) & 0x1f, mant = h & 0x3ff;
  uint32_t bits;
  if (exp == 0) {
    if (mant == 0) {
      bits = sign;
    } else {  // subnormal: normalise
      int e = -1;
      do { mant <<= 1; ++e; } while (!(mant & 0x400));
      bits = sign | ((127 - 15 - e) << 23) | ((mant & 0x3ff) << 13);
    }
  } else if (exp == 31) {
    bits = sign | 0x7f800000u | (mant << 13);
  } else {
    bits = sign | ((exp + 127 - 15) << 23) | (mant << 13);
  }
  return std::bit_cast<float>(bits);
}

uint16_t float_to_half(float f) {
  uint32_t x = std::bit_cast<uint32_t>(f);
  uint32_t sign = (x >> 16) & 0x8000u;
  uint32_t absx = x & 0x7fffffffu;
  if (absx >= 0x7f800000u) return static_cast<uint16_t>(sign | 0x7c00u | (absx > 0x7f800000u ? 0x200u : 0));
  if (absx >= 0x477ff000u) return static_cast<uint16_t>(sign | 0x7c00u);  // overflow -> inf
  if (absx < 0x38800000u) {  // subnormal or zero in half
    float a = std::bit_cast<float>(absx);
    // Scaling by 2^24 puts the half subnormal grid on integers; nearbyint rounds to even.
    uint32_t m = static_cast<uint32_t>(std::nearbyint(a * 16777216.0f));
    return static_cast<uint16_t>(sign | m);
  }
  uint32_t mant = absx & 0x7fffffu;
  uint32_t exp = (absx >> 23) - 127 + 15;
  uint32_t h = (exp << 10) | (mant >> 13);
  uint32_t rest = mant & 0x1fffu;
  if (rest > 0x1000u || (rest == 0x1000u && (h & 1u))) ++h;  // round half to even
  return static_cast<uint16_t>(sign | h);
}

float bf16_to_float(uint16_t h) { return std::bit_cast<float>(static_cast<uint32_t>(h) << 16); }

namespace {
// A float converted to an integer type must be a whole number in its range (an index stored as
// float64, as some MANO files do): anything else is undefined behaviour in C++, and a wrong
// index in the file (fuzzer finding: NaN into int64).
template <class Out>
Out from_float(double x, DType t) {
  if constexpr (std::is_integral_v<Out>) {
    constexpr double lo = double(std::numeric_limits<Out>::min()), hi = -lo;  // 2^63 for int64
    if (!(x >= lo && x < hi) || x != std::trunc(x))
      throw InputError(std::string("a ") + dtype_name(t) + " value " + std::to_string(x) +
                       " where a whole number is expected");
  }
  return static_cast<Out>(x);
}

// The element count, once the bytes are known to hold exactly that many elements.
int64_t checked_count(const Array& a) {
  const int64_t n = a.numel();
  if (static_cast<int64_t>(a.bytes.size()) != n * static_cast<int64_t>(dtype_size(a.dtype)))
    throw InputError("array of shape " + a.shape_str() + " and dtype " + dtype_name(a.dtype) +
                     " holds " + std::to_string(a.bytes.size()) + " bytes");
  return n;
}

template <class Out>
void convert(const Array& a, Out* out) {
  const int64_t n = checked_count(a);
  if constexpr (std::is_same_v<Out, float>)
    if (a.dtype == DType::F32) {  // most weights: a copy, not a per-element switch
      if (n) std::memcpy(out, a.bytes.data(), a.bytes.size());
      return;
    }
  for (int64_t i = 0; i < n; ++i) {
    Out v{};
    switch (a.dtype) {
      case DType::F32: v = from_float<Out>(a.data<float>()[i], a.dtype); break;
      case DType::F64: v = from_float<Out>(a.data<double>()[i], a.dtype); break;
      case DType::F16: v = from_float<Out>(half_to_float(a.data<uint16_t>()[i]), a.dtype); break;
      case DType::BF16: v = from_float<Out>(bf16_to_float(a.data<uint16_t>()[i]), a.dtype); break;
      case DType::I64: v = static_cast<Out>(a.data<int64_t>()[i]); break;
      case DType::I32: v = static_cast<Out>(a.data<int32_t>()[i]); break;
      case DType::U32: v = static_cast<Out>(a.data<uint32_t>()[i]); break;
      case DType::I16: v = static_cast<Out>(a.data<int16_t>()[i]); break;
      case DType::I8: v = static_cast<Out>(a.data<int8_t>()[i]); break;
      case DType::U8: v = static_cast<Out>(a.data<uint8_t>()[i]); break;
      case DType::Bool: v = static_cast<Out>(a.data<uint8_t>()[i] != 0); break;
    }
    out[i] = v;
  }
}

template <class Out>
std::vector<Out> convert(const Array& a) {
  std::vector<Out> out(static_cast<size_t>(checked_count(a)));
  convert(a, out.data());
  return out;
}

template <class T>
Array make(DType t, std::vector<int64_t> shape, const std::vector<T>& values) {
  Array a;
  a.dtype = t;
  a.shape = std::move(shape);
  if (a.numel() != static_cast<int64_t>(values.size()))
    throw std::invalid_argument("Array: " + std::to_string(values.size()) +
                                " values for shape " + a.shape_str());
  a.bytes.resize(values.size() * sizeof(T));
  // memcpy from an empty vector's null data() is undefined even for 0 bytes (UBSan finding).
  if (!values.empty()) std::memcpy(a.bytes.data(), values.data(), a.bytes.size());
  return a;
}
}  // namespace

std::vector<float> Array::to_f32() const { return convert<float>(*this); }
void Array::to_f32(float* out) const { convert<float>(*this, out); }
std::vector<double> Array::to_f64() const { return convert<double>(*this); }
std::vector<int64_t> Array::to_i64() const { return convert<int64_t>(*this); }

Array Array::f32(std::vector<int64_t> shape, const std::vector<float>& v) { return make(DType::F32, std::move(shape), v); }
Array Array::f64(std::vector<int64_t> shape, const std::vector<double>& v) { return make(DType::F64, std::move(shape), v); }
Array Array::i64(std::vector<int64_t> shape, const std::vector<int64_t>& v) { return make(DType::I64, std::move(shape), v); }
Array Array::boolean(std::vector<int64_t> shape, const std::vector<bool>& v) {
  std::vector<uint8_t> b(v.begin(), v.end());
  return make(DType::Bool, std::move(shape), b);
}

Array Array::cast(DType to) const {
  if (to == dtype) return *this;
  Array out;
  out.dtype = to;
  out.shape = shape;
  const int64_t n = numel();
  out.bytes.resize(static_cast<size_t>(n) * dtype_size(to));
  if (to == DType::F16) {
    auto f = to_f32();
    for (int64_t i = 0; i < n; ++i) out.data<uint16_t>()[i] = float_to_half(f[i]);
  } else if (to == DType::F32) {
    convert(*this, out.data<float>());
  } else if (to == DType::F64) {
    convert(*this, out.data<double>());
  } else if (to == DType::I64) {
    convert(*this, out.data<int64_t>());
  } else {
    throw std::invalid_argument(std::string("Array::cast to ") + dtype_name(to) + " unsupported");
  }
  return out;
}

}  // namespace haptic
