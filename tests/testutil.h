#pragma once
// What every test shares: one Vulkan context per process, fixture lookup with a clear skip,
// seeded random data (the seed is printed on failure), and error measures.
#include "engine/context.h"
#include "model/io/array.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <vector>

namespace haptic::test {

// The process-wide context (validation on when HAPTIC_VK_VALIDATE=1, as ctest sets it).
hvk::Context& vk();

// Path of a file in the fixtures folder (HAPTIC_FIXTURES: tests/fixtures assembled by CMake),
// or "" when it is missing.
std::string fixture(const std::string& name);

// The fixtures are part of the repository, so a missing one is a failure, not a skip: a
// suite that skips them would pass without testing the network against the official code.
#define HAPTIC_REQUIRE_FIXTURE(var, name)                                                     \
  std::string var = ::haptic::test::fixture(name);                                            \
  if (var.empty()) GTEST_FAIL() << "fixture " << name << " missing from HAPTIC_FIXTURES ('"     \
                                << (std::getenv("HAPTIC_FIXTURES") ? std::getenv("HAPTIC_FIXTURES") : "") \
                                << "'; tests/fixtures is assembled by CMake's configure step)"

// Deterministic data; tests print the seed with SCOPED_TRACE so a failure can be rerun.
std::vector<float> random_floats(size_t n, uint64_t seed, float lo = -1.f, float hi = 1.f);

// The message of the InputError that f throws, or "<no InputError>" (tests search it for the
// file, field and expectation the error must name).
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "<no InputError>";
}

// A folder of its own for the running test, removed afterwards; `dir / "name"` is a path in it.
struct TempDir {
  std::filesystem::path p;
  TempDir();
  ~TempDir();
  std::string operator/(const std::string& name) const { return (p / name).string(); }
};

// The path of MediaPipe model `file` (e.g. "palm_detection_full.tflite") in the folder the
// program itself uses (haptic::detector_models_dir(): $HAPTIC_MODELS, else the user cache that
// tools/setup.sh fills), or "" when it is not there.
std::string detector_model_file(const std::string& file);

// Skips a test that needs detector model `file` where it is not installed, and fails it
// under CI=true (CI installs them, so a missing one is a broken set-up, not a skip).
#define HAPTIC_REQUIRE_DETECTOR_MODEL(var, file)                                               \
  const std::string var = ::haptic::test::detector_model_file(file);                           \
  if (var.empty()) {                                                                           \
    const char* ci_ = std::getenv("CI");                                                       \
    if (ci_ && std::string(ci_) == "true")                                                     \
      GTEST_FAIL() << file << " is not in the detector models folder (haptic models fetch)"; \
    GTEST_SKIP() << file << " is not in the detector models folder (haptic models fetch)";   \
  }

// Skips the running test with "not supported: ..." unless `shader` was among the shaders the
// recorder dispatched (hvk::Recorder::shaders_run()): a test that asks for a variant the device
// lacks must not pass on the op's fallback.
#define HAPTIC_SKIP_UNLESS_RAN(rec, shader)                                                    \
  do {                                                                                         \
    if (!(rec).shaders_run().count(shader))                                                    \
      GTEST_SKIP() << "not supported: " << (shader) << " did not run on " << ::haptic::test::vk().info().name \
                   << " (ran " << ::haptic::test::joined((rec).shaders_run()) << ")";            \
  } while (0)
std::string joined(const std::set<std::string>& names);

double max_abs(const std::vector<float>& a);
double max_abs_diff(const std::vector<float>& a, const std::vector<float>& b);

// Sets an environment variable (a kernel choice) for one scope and puts the old value back.
class EnvGuard {
 public:
  EnvGuard(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    ::setenv(name, value, 1);
  }
  ~EnvGuard() {
    if (old_) ::setenv(name_.c_str(), old_->c_str(), 1);
    else ::unsetenv(name_.c_str());
  }
  EnvGuard(const EnvGuard&) = delete;
  EnvGuard& operator=(const EnvGuard&) = delete;

 private:
  std::string name_;
  std::optional<std::string> old_;
};

}  // namespace haptic::test
