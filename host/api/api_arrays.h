#pragma once
// Arrays between the library's plain types and the project's haptic::Array.
#include "haptic_vk/api.h"
#include "model/io/array.h"

#include <string>

namespace haptic_vk::detail {

Array to_api(const haptic::Array& a);
Arrays to_api(const haptic::ArrayMap& m);
// A copy of the caller's view; InputError naming `where` for an unknown dtype, a negative
// dimension or a null pointer with elements.
haptic::Array from_view(const ArrayView& v, const std::string& where);

}  // namespace haptic_vk::detail
