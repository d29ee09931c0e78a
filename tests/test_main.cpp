// The main of every test program: GoogleTest plus a listener that records every test during
// which the Vulkan validation layer printed a message; the program then exits non-zero, so
// ctest (which runs one test per process) marks exactly that test failed.
#include "engine/context.h"
#include "engine/coverage.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

namespace {

std::vector<std::string> g_noisy;

class ValidationListener : public testing::EmptyTestEventListener {
  uint64_t before_ = 0;
  void OnTestStart(const testing::TestInfo&) override { before_ = hvk::validation_message_count(); }
  void OnTestEnd(const testing::TestInfo& info) override {
    uint64_t n = hvk::validation_message_count() - before_;
    if (n != 0)
      g_noisy.push_back(std::string(info.test_suite_name()) + "." + info.name() + ": " +
                        std::to_string(n) + " message(s)");
  }
};

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  testing::UnitTest::GetInstance()->listeners().Append(new ValidationListener);
  int rc = RUN_ALL_TESTS();
  hvk::append_coverage_log();  // tools/vk_coverage.sh
  for (const auto& s : g_noisy) std::fprintf(stderr, "FAILED (Vulkan validation): %s\n", s.c_str());
  return g_noisy.empty() ? rc : 1;
}
