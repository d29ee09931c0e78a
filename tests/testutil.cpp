#include "tests/testutil.h"

#include "model/io/detector_models.h"
#include "model/io/random_weights.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include <unistd.h>

namespace haptic::test {

hvk::Context& vk() {
  static std::unique_ptr<hvk::Context> ctx = std::make_unique<hvk::Context>();
  return *ctx;
}

std::string detector_model_file(const std::string& file) {
  std::filesystem::path p;
  try {
    p = std::filesystem::path(detector_models_dir()) / file;
  } catch (const InputError&) {  // neither HAPTIC_MODELS nor a home folder
    return "";
  }
  return std::filesystem::is_regular_file(p) ? p.string() : "";
}

std::string joined(const std::set<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

std::string fixture(const std::string& name) {
  const char* dir = std::getenv("HAPTIC_FIXTURES");
  if (!dir || !*dir) return "";
  std::filesystem::path p = std::filesystem::path(dir) / name;
  return std::filesystem::exists(p) ? p.string() : "";
}

std::vector<float> random_floats(size_t n, uint64_t seed, float lo, float hi) {
  return uniform_floats(n, seed, lo, hi);
}

TempDir::TempDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  p = std::filesystem::temp_directory_path() /
      ("haptic_test_" + std::to_string(::getpid()) + "_" + (info ? info->name() : "none"));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(p, ec);
}

double max_abs(const std::vector<float>& a) {
  double m = 0;
  for (float x : a) m = std::max(m, std::abs(static_cast<double>(x)));
  return m;
}

double max_abs_diff(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size()) return INFINITY;
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    double d = std::abs(static_cast<double>(a[i]) - b[i]);
    if (std::isnan(d)) return INFINITY;
    m = std::max(m, d);
  }
  return m;
}

}  // namespace haptic::test
