#pragma once
// The library's one error rule (haptic_vk/api.h): the project's InputError becomes
// haptic_vk::InputError with the same message, anything else std::runtime_error.
#include "haptic_vk/api.h"
#include "model/io/array.h"

#include <exception>
#include <stdexcept>
#include <utility>

namespace haptic_vk::detail {

template <class F>
auto guarded(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const haptic_vk::InputError&) {
    throw;
  } catch (const haptic::InputError& e) {
    throw haptic_vk::InputError(e.what());
  } catch (const std::runtime_error&) {
    throw;  // already the right kind, and a caller's own exception (a progress callback's) passes
  } catch (const std::exception& e) {
    // std::invalid_argument inside the project is a bug of ours, not the caller's input.
    throw std::runtime_error(e.what());
  }
}

}  // namespace haptic_vk::detail
