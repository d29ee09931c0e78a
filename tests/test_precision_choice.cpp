// `--precision` (host/precision_choice.h): the rule for auto, explicit choices checked against
// the backend, and --f16 as the alias of --precision f16.
#include "host/precision_choice.h"
#include "model/ref/cpu_isa.h"
#include "testutil.h"

#include <gtest/gtest.h>

namespace haptic {
namespace {

using ref::CpuBf16;

// A measurement that must not be taken.
double not_measured() {
  ADD_FAILURE() << "auto measured where the rule needs no measurement";
  return 0;
}

TEST(PrecisionChoice, AutoTakesBf16OnlyWithBf16UnitsAndASpeedup) {
  PrecisionChoice c = choose_precision("auto", "cpu", CpuBf16::None, not_measured);
  EXPECT_EQ(c.precision, "f32");
  EXPECT_NE(c.why.find("no bf16 units"), std::string::npos) << c.why;
  c = choose_precision("auto", "cpu", CpuBf16::AmxBf16, [] { return 3.0; });
  EXPECT_EQ(c.precision, "bf16");
  EXPECT_NE(c.why.find("amx_bf16"), std::string::npos) << c.why;
  EXPECT_NE(c.why.find("3.00x"), std::string::npos) << c.why;
  c = choose_precision("auto", "cpu", CpuBf16::Avx512Bf16, [] { return kBf16MinSpeedup; });
  EXPECT_EQ(c.precision, "f32") << "a speedup within noise is not faster";
  EXPECT_NE(c.why.find("only"), std::string::npos) << c.why;
  c = choose_precision("auto", "vulkan", CpuBf16::AmxBf16, not_measured);
  EXPECT_EQ(c.precision, "f32");
  EXPECT_NE(c.why.find("Vulkan"), std::string::npos) << c.why;
}

TEST(PrecisionChoice, ThisMachine) {
  // On a CPU without bf16 units (the AVX2 EPYCs) auto is f32 without measuring; with them it
  // measures, and the reason says which.
  const CpuBf16 here = ref::cpu_native_bf16();
  const PrecisionChoice c = choose_precision("auto", "cpu", here, [] { return 1.0; });
  std::printf("  bf16 units: %s; auto with a 1.0x speedup: %s (%s)\n", ref::bf16_unit_name(here).c_str(),
              c.precision.c_str(), c.why.c_str());
  EXPECT_EQ(c.precision, "f32");
  EXPECT_NE(c.why.find(here == CpuBf16::None ? "no bf16 units" : ref::bf16_unit_name(here)), std::string::npos);
}

TEST(PrecisionChoice, ExplicitChoicesAreCheckedAgainstTheBackend) {
  for (const char* p : {"f32", "bf16"}) {
    const PrecisionChoice c = choose_precision(p, "cpu", CpuBf16::None, not_measured);
    EXPECT_EQ(c.precision, p);
    EXPECT_NE(c.why.find("--precision " + std::string(p)), std::string::npos) << c.why;
  }
  EXPECT_EQ(choose_precision("f16", "vulkan", CpuBf16::None, not_measured).precision, "f16");
  EXPECT_NE(test::error_of([] { choose_precision("f16", "cpu", CpuBf16::AmxBf16, not_measured); })
                .find("the CPU path has no fp16"),
            std::string::npos);
  EXPECT_NE(test::error_of([] { check_precision_backend("bf16", "vulkan"); }).find("no bf16 path"),
            std::string::npos);
  EXPECT_EQ(test::error_of([] { check_precision_backend("auto", "vulkan"); }), "<no InputError>");
  EXPECT_NE(test::error_of([] { choose_precision("fp8", "cpu", CpuBf16::None, not_measured); }).find("fp8"),
            std::string::npos);
}

TEST(PrecisionChoice, F16IsAnAliasOfPrecisionF16) {
  auto parse = [](std::vector<std::string> args) {
    CLI::App app;
    std::string precision = "f32";
    add_precision_options(app, precision);
    std::reverse(args.begin(), args.end());
    app.parse(args);
    return precision;
  };
  EXPECT_EQ(parse({}), "f32");
  EXPECT_EQ(parse({"--f16"}), "f16");
  EXPECT_EQ(parse({"--precision", "bf16"}), "bf16");
  EXPECT_EQ(parse({"--precision", "auto"}), "auto");
  EXPECT_THROW(parse({"--f16", "--precision", "bf16"}), CLI::ExcludesError);
  EXPECT_THROW(parse({"--precision", "fp8"}), CLI::ValidationError);
}

}  // namespace
}  // namespace haptic
