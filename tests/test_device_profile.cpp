// The device profile (engine/device_profile.h): its two variables read by allow-list, what it
// switches off, and on this machine's device every feature off (natively and under the GPU
// profile): no CPU-shaped kernel, no mapped device memory under the GPU profile, and a
// self-check that ran only the kernels that remain, each agreeing with the CPU reference.
#include "engine/device_profile.h"
#include "model/ops/device.h"
#include "model/ops/kernel_self_check.h"
#include "tests/testutil.h"

namespace haptic::test {
namespace {

using hvk::DeviceProfile;

std::string parse_error(const char* profile, const char* disable) {
  try {
    DeviceProfile::parse(profile, disable);
  } catch (const hvk::Error& e) {
    return e.what();
  }
  return "";
}

TEST(DeviceProfile, ParsedByAllowList) {
  EXPECT_EQ(DeviceProfile::parse(nullptr, nullptr).describe(), "native");
  EXPECT_EQ(DeviceProfile::parse("native", "").describe(), "native");
  EXPECT_EQ(DeviceProfile::parse("gpu", nullptr).describe(), "gpu");
  EXPECT_EQ(DeviceProfile::parse("gpu", "texels,f16").describe(), "gpu; off: f16, texels");
  EXPECT_EQ(DeviceProfile::parse(nullptr, "subgroup,,coop").describe(), "native; off: coop, subgroup");
  EXPECT_EQ(DeviceProfile::parse(nullptr, "all").describe(), "native; off: f16, coop, subgroup, texels");
  const std::string e1 = parse_error("GPU", nullptr);
  EXPECT_NE(e1.find("HAPTIC_VK_PROFILE='GPU'"), std::string::npos) << e1;
  EXPECT_NE(e1.find("expected gpu or native"), std::string::npos) << e1;
  const std::string e2 = parse_error(nullptr, "f16,texel");
  EXPECT_NE(e2.find("HAPTIC_VK_DISABLE='f16,texel'"), std::string::npos) << e2;
  EXPECT_NE(e2.find("'texel' is not a feature"), std::string::npos) << e2;
}

TEST(DeviceProfile, SwitchesOffWhatItNames) {
  hvk::DeviceInfo d;
  d.type = "cpu";
  d.storage_16bit = d.shader_float16 = d.coop_matmul_f16 = d.subgroup_arithmetic = d.texel_buffers = true;
  hvk::DeviceInfo native = d;
  hvk::apply_profile(DeviceProfile::parse(nullptr, nullptr), native);
  EXPECT_TRUE(native.cpu_kernels);
  EXPECT_TRUE(native.coop_matmul_f16 && native.texel_buffers && native.subgroup_arithmetic);
  hvk::DeviceInfo gpu = d;
  hvk::apply_profile(DeviceProfile::parse("gpu", nullptr), gpu);
  EXPECT_FALSE(gpu.cpu_kernels);
  EXPECT_EQ(gpu.profile, "gpu");
  // fp16 off takes the matrix units with it (they multiply fp16).
  hvk::DeviceInfo f16 = d;
  hvk::apply_profile(DeviceProfile::parse(nullptr, "f16"), f16);
  EXPECT_FALSE(f16.storage_16bit || f16.shader_float16 || f16.coop_matmul_f16);
  EXPECT_TRUE(f16.subgroup_arithmetic && f16.texel_buffers);
  hvk::DeviceInfo off = d;
  hvk::apply_profile(DeviceProfile::parse(nullptr, "all"), off);
  EXPECT_FALSE(off.storage_16bit || off.shader_float16 || off.coop_matmul_f16 || off.subgroup_arithmetic ||
               off.texel_buffers);
  // A GPU stays a GPU whatever the profile.
  hvk::DeviceInfo discrete = d;
  discrete.type = "discrete";
  hvk::apply_profile(DeviceProfile::parse(nullptr, nullptr), discrete);
  EXPECT_FALSE(discrete.cpu_kernels);
}

// Every feature off but the device's own kernel shapes: each family ends on a variant that ran
// and agrees with the CPU reference; the CPU-shaped variants (which read texel buffers) are
// "not supported", never failed.
TEST(DeviceProfile, EveryFeatureOffStillPassesTheSelfCheck) {
  hvk::ContextOptions o;
  o.profile = DeviceProfile::parse(nullptr, "all");
  hvk::Context ctx(o);
  ops::Device dev(ctx);
  const ops::SelfCheck s = ops::run_self_check(dev, {});
  for (const auto& f : s.families) {
    std::printf("  %s\n", ops::describe(f).c_str());
    ASSERT_FALSE(f.tried.empty());
    for (size_t i = 0; i + 1 < f.tried.size(); ++i) EXPECT_FALSE(f.tried[i].supported) << ops::describe(f);
    EXPECT_TRUE(f.tried.back().pass) << ops::describe(f);
    EXPECT_EQ(f.used_shaders.find("_lp"), std::string::npos) << ops::describe(f);
    EXPECT_NE(f.used, "attention_rows");
    EXPECT_NE(f.used, "layernorm_rows");
  }
}

TEST(DeviceProfile, GpuProfileWithEveryFeatureOffOnThisDevice) {
  hvk::ContextOptions o;
  o.profile = DeviceProfile::parse("gpu", "all");
  hvk::Context ctx(o);
  EXPECT_FALSE(ctx.info().cpu_kernels);
  EXPECT_TRUE(ctx.forbid_device_mapping());
  EXPECT_EQ(ctx.info().profile, "gpu; off: f16, coop, subgroup, texels");
  EXPECT_FALSE(ctx.info().texel_buffers || ctx.info().subgroup_arithmetic || ctx.info().coop_matmul_f16);
  ops::Device dev(ctx);
  const ops::SelfCheck s = ops::run_self_check(dev, {});
  std::set<std::string> used, ran;
  for (const auto& f : s.families) {
    std::printf("  %s\n", ops::describe(f).c_str());
    EXPECT_TRUE(f.tried.back().pass) << ops::describe(f);
    used.insert(f.used);
    ran.insert(f.used_shaders);
  }
  EXPECT_EQ(used, (std::set<std::string>{"matmul_tiled", "matmul_tiled_f16w", "attention_generic", "layernorm",
                                         "conv_tiled", "mano_skin"}));
  // None of the CPU-shaped kernels (lanes, rows, lp) ran for the families' chosen variants.
  for (const auto& r : ran) EXPECT_EQ(r.find("_lp"), std::string::npos) << r;
}

}  // namespace
}  // namespace haptic::test
