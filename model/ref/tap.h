#pragma once
// An optional observer of named intermediates, so tests can compare a stage against the
// official implementation's recorded values (the fixtures' dbg_* arrays) without the network
// keeping them.
#include <cstddef>
#include <functional>
#include <string>

namespace haptic::ref {

using Tap = std::function<void(const std::string& name, const float* data, size_t count)>;

inline void tap(const Tap* t, const std::string& name, const float* data, size_t count) {
  if (t && *t) (*t)(name, data, count);
}

}  // namespace haptic::ref
