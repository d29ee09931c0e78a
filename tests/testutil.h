#pragma once
// What every test shares: one Vulkan context per process, fixture lookup with a clear skip,
// seeded random data (the seed is printed on failure), and error measures.
#include "engine/context.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace haptic::test {

// The process-wide context (validation on when HAPTIC_VK_VALIDATE=1, as ctest sets it).
hvk::Context& vk();

// Path of a file in ../shared/fixtures, or "" when the folder is absent.
std::string fixture(const std::string& name);

#define HAPTIC_REQUIRE_FIXTURE(var, name)                                                  \
  std::string var = ::haptic::test::fixture(name);                                         \
  if (var.empty()) GTEST_SKIP() << "fixtures folder absent (../shared/fixtures): " << name

// Deterministic data; tests print the seed with SCOPED_TRACE so a failure can be rerun.
std::vector<float> random_floats(size_t n, uint64_t seed, float lo = -1.f, float hi = 1.f);

double max_abs(const std::vector<float>& a);
double max_abs_diff(const std::vector<float>& a, const std::vector<float>& b);

}  // namespace haptic::test
