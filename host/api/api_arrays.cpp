#include "api_arrays.h"

#include <cstring>

namespace haptic_vk {

namespace {

const haptic::DType kDTypes[] = {haptic::DType::F32, haptic::DType::F64, haptic::DType::F16,
                                 haptic::DType::I64, haptic::DType::I32, haptic::DType::I16,
                                 haptic::DType::I8,  haptic::DType::U8,  haptic::DType::Bool,
                                 haptic::DType::U32};

bool parse_dtype(const std::string& name, haptic::DType* out) {
  for (haptic::DType t : kDTypes)
    if (name == haptic::dtype_name(t)) {
      *out = t;
      return true;
    }
  return false;
}

}  // namespace

int64_t Array::size() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

size_t Array::itemsize() const {
  haptic::DType t;
  if (!parse_dtype(dtype, &t)) throw std::runtime_error("haptic_vk::Array: unknown dtype '" + dtype + "'");
  return haptic::dtype_size(t);
}

namespace detail {

Array to_api(const haptic::Array& a) {
  Array out;
  out.dtype = haptic::dtype_name(a.dtype);
  out.shape = a.shape;
  out.bytes.assign(a.bytes.begin(), a.bytes.end());
  return out;
}

Arrays to_api(const haptic::ArrayMap& m) {
  Arrays out;
  for (const auto& [k, a] : m) out.emplace(k, to_api(a));
  return out;
}

haptic::Array from_view(const ArrayView& v, const std::string& where) {
  haptic::Array a;
  if (!parse_dtype(v.dtype, &a.dtype))
    throw InputError(where + ": dtype " + v.dtype + " is not one of float32, float64, float16, int64, "
                     "int32, int16, int8, uint8, bool, uint32");
  for (int64_t d : v.shape)
    if (d < 0) throw InputError(where + ": shape " + haptic::shape_str(v.shape) + " has a negative dimension");
  a.shape = v.shape;
  const int64_t n = haptic::checked_numel(a.shape, where);
  const size_t bytes = size_t(n) * haptic::dtype_size(a.dtype);
  if (bytes > 0 && !v.data) throw InputError(where + ": no data for shape " + haptic::shape_str(v.shape));
  a.bytes.resize(bytes);
  if (bytes) std::memcpy(a.bytes.data(), v.data, bytes);
  return a;
}

}  // namespace detail
}  // namespace haptic_vk
