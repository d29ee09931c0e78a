#include "kernels/embedded.h"

#include <stdexcept>
#include <string>

namespace haptic::kernels {

const Spirv& get(std::string_view name) {
  for (const Spirv& s : all())
    if (name == s.name) return s;
  throw std::out_of_range("no embedded shader named '" + std::string(name) + "'");
}

}  // namespace haptic::kernels
