// The engine on its own: device choice, the recorder's hazard tracking (a barrier exactly where
// a dispatch touches what an earlier, unsynchronised one wrote or read), the pipeline cache and
// its file, arenas, transfers, timestamps.
#include "engine/shader_limits.h"
#include "kernels/embedded.h"
#include "model/ops/device.h"
#include "tests/testutil.h"

#include <cstdlib>
#include <filesystem>

namespace haptic::test {
namespace {

hvk::DeviceInfo fake(uint32_t i, const char* type) {
  hvk::DeviceInfo d;
  d.index = i;
  d.type = type;
  d.name = type;
  return d;
}

// The SPIR-V reader behind PipelineCache's limit check (engine/shader_limits.h): fixed and
// specialised workgroup sizes, shared arrays of constant and of specialised length, and the
// refusal naming the limit and both values.
TEST(Engine, ShaderNeedsFromSpirvAndTheLimitsTheyExceed) {
  // local_size 16×16; xs[16][65] + ws[16][65] floats (BK 16, BM = BN 64, padded by one).
  const auto tiled = hvk::shader_needs(kernels::get("matmul_tiled").code(), {});
  EXPECT_EQ(tiled.local[0], 16u);
  EXPECT_EQ(tiled.local[1], 16u);
  EXPECT_EQ(tiled.local[2], 1u);
  EXPECT_TRUE(tiled.shared_known);
  EXPECT_EQ(tiled.shared_bytes, 2u * 16 * 65 * 4);
  // local_size_x_id 0 and WG (id 1): q_s[256] + w_s[WG] + red[WG] floats.
  const std::vector<uint32_t> spec = {128u, 128u};
  const auto attn = hvk::shader_needs(kernels::get("attention").code(), spec);
  EXPECT_EQ(attn.local[0], 128u);
  EXPECT_EQ(attn.local[1], 1u);
  EXPECT_EQ(attn.shared_bytes, (256u + 128 + 128) * 4);
  VkPhysicalDeviceLimits lim{};
  lim.maxComputeWorkGroupInvocations = 256;
  lim.maxComputeWorkGroupSize[0] = lim.maxComputeWorkGroupSize[1] = 256;
  lim.maxComputeWorkGroupSize[2] = 64;
  lim.maxComputeSharedMemorySize = 32768;  // SwiftShader's
  EXPECT_EQ(hvk::exceeded_limit("matmul_tiled", tiled, lim), "");
  lim.maxComputeWorkGroupInvocations = 128;  // the spec's minimum
  EXPECT_EQ(hvk::exceeded_limit("matmul_tiled", tiled, lim),
            "shader matmul_tiled: a workgroup of 256 invocations; the device's "
            "maxComputeWorkGroupInvocations is 128");
  lim.maxComputeWorkGroupInvocations = 256;
  lim.maxComputeSharedMemorySize = 8192;
  EXPECT_EQ(hvk::exceeded_limit("matmul_tiled", tiled, lim),
            "shader matmul_tiled: 8320 bytes of shared memory; the device's maxComputeSharedMemorySize is 8192");
}

TEST(Engine, DeviceChoicePrefersDiscreteThenIntegratedThenCpu) {
  std::vector<hvk::DeviceInfo> devs = {fake(0, "cpu"), fake(1, "integrated"), fake(2, "discrete")};
  unsetenv("HAPTIC_VK_DEVICE");
  EXPECT_EQ(hvk::Context::choose_device(devs, {}), 2u);
  devs.pop_back();
  EXPECT_EQ(hvk::Context::choose_device(devs, {}), 1u);
  hvk::ContextOptions o;
  o.device_index = 0;
  EXPECT_EQ(hvk::Context::choose_device(devs, o), 0u);
  o.device_index = 5;
  EXPECT_THROW(hvk::Context::choose_device(devs, o), hvk::Error);
  setenv("HAPTIC_VK_DEVICE", "0", 1);
  EXPECT_EQ(hvk::Context::choose_device(devs, {}), 0u);
  setenv("HAPTIC_VK_DEVICE", "x", 1);
  EXPECT_THROW(hvk::Context::choose_device(devs, {}), hvk::Error);
  unsetenv("HAPTIC_VK_DEVICE");
  EXPECT_THROW(hvk::Context::choose_device({}, {}), hvk::Error);
}

TEST(Engine, ListingDevicesLeavesALiveContextWorking) {
  hvk::Context& ctx = vk();
  auto devs = hvk::Context::list_devices();
  ASSERT_FALSE(devs.empty());
  ops::Device d(ctx);
  auto s = d.upload({1.f, 2.f, 3.f, 4.f});
  d.rec().begin();
  ops::scale(d.gpu(), s, 2.f, 4);
  d.rec().submit();
  EXPECT_EQ(d.download(s, 4), (std::vector<float>{2.f, 4.f, 6.f, 8.f}));
}

TEST(Engine, BarriersOnlyWhereAHazardIs) {
  ops::Device d(vk());
  const std::vector<float> one(256, 1.f), two(512, 1.f);
  auto a = d.upload(one), b = d.upload(one), c = d.upload(one), big = d.upload(two);
  auto lo = big.sub(0, 256 * 4), hi = big.sub(256 * 4, 256 * 4);
  d.rec().begin();
  ops::scale(d.gpu(), a, 2.f, 256);  // writes a
  ops::scale(d.gpu(), b, 2.f, 256);  // writes b: independent, no barrier
  EXPECT_EQ(d.rec().barrier_count(), 0u);
  ops::add(d.gpu(), c, a, 256);      // reads a (written above): read-after-write
  EXPECT_EQ(d.rec().barrier_count(), 1u);
  ops::scale(d.gpu(), lo, 2.f, 256);  // disjoint halves of one buffer: no barrier
  ops::scale(d.gpu(), hi, 2.f, 256);
  EXPECT_EQ(d.rec().barrier_count(), 1u);
  ops::scale(d.gpu(), a, 3.f, 256);   // a was read by the add: write-after-read
  EXPECT_EQ(d.rec().barrier_count(), 2u);
  ops::scale(d.gpu(), lo, 2.f, 256);  // lo's last write came before that barrier: none
  EXPECT_EQ(d.rec().barrier_count(), 2u);
  ops::scale(d.gpu(), lo, 2.f, 256);  // write-after-write on lo
  EXPECT_EQ(d.rec().barrier_count(), 3u);
  d.rec().submit();
  EXPECT_EQ(d.rec().dispatch_count(), 8u);
  // The values say the order held.
  EXPECT_EQ(d.download(a, 256), std::vector<float>(256, 6.f));   // 1·2·3
  EXPECT_EQ(d.download(c, 256), std::vector<float>(256, 3.f));   // 1 + a after ·2
  auto halves = d.download(big, 512);
  EXPECT_EQ(std::vector<float>(halves.begin(), halves.begin() + 256), std::vector<float>(256, 8.f));
  EXPECT_EQ(std::vector<float>(halves.begin() + 256, halves.end()), std::vector<float>(256, 2.f));
}

// Texel-buffer bindings (engine/pipeline.h texel_mask, recorder.h in_texels): a binding of the
// other kind, a misaligned view or a written texel buffer is refused with the reason.
TEST(Engine, TexelBindingsAreChecked) {
  ops::Device d(vk());
  const std::vector<float> v(64, 1.f);
  auto x = d.upload(v), w = d.upload(v), y = d.upload(v);
  constexpr VkFormat kVec4 = VK_FORMAT_R32G32B32A32_SFLOAT;
  const hvk::Pipeline& p = d.gpu().pipeline("matmul_lp", 5, 36, {8, 1, 1, 1, 0, 0, 0}, 0b11u);
  EXPECT_EQ(p.texel_mask, 0b11u);
  const uint32_t push[9] = {1, 4, 16, 0, 0, 0, 0, 16, 4};  // M, N, K, offsets, ldx, ldy
  auto error = [&](std::initializer_list<hvk::Binding> b) {
    try {
      d.rec().dispatch(p, b, push, sizeof(push), 1);
    } catch (const hvk::Error& e) {
      return std::string(e.what());
    }
    return std::string("<no error>");
  };
  d.rec().begin();
  EXPECT_NE(error({hvk::in(x), hvk::in_texels(w, kVec4), hvk::in(y), hvk::in(y), hvk::out(y)})
                .find("binding 0 is a texel buffer, given as a storage buffer"),
            std::string::npos);
  EXPECT_NE(error({hvk::in_texels(x, kVec4), hvk::in_texels(w, kVec4), hvk::in_texels(y, kVec4),
                   hvk::in(y), hvk::out(y)})
                .find("binding 2 is a storage buffer, given as texels"),
            std::string::npos);
  EXPECT_NE(error({hvk::in_texels(x.sub(4, 128), kVec4), hvk::in_texels(w, kVec4), hvk::in(y),
                   hvk::in(y), hvk::out(y)})
                .find("texel buffer at offset"),
            std::string::npos);
  EXPECT_FALSE(d.gpu().texels_fit(x.sub(4, 128), 16));
  EXPECT_TRUE(d.gpu().texels_fit(x, 16));
  // A well-formed dispatch records and runs: one row of Y = X·Wᵀ over K = 16 ones is 16, the
  // rest of Y stays as it was.
  EXPECT_EQ(error({hvk::in_texels(x, kVec4), hvk::in_texels(w, kVec4), hvk::in(y), hvk::in(y),
                   hvk::out(y)}),
            "<no error>");
  d.rec().submit();
  std::vector<float> want(16, 1.f);
  std::fill(want.begin(), want.begin() + 4, 16.f);
  EXPECT_EQ(d.download(y, 16), want);
}

// A recording that failed half-way (here a refused binding) is abandoned: nothing runs, and the
// recorder records and runs the next one as if the failure had not happened.
TEST(Engine, AnAbandonedRecordingLeavesTheRecorderUsable) {
  ops::Device d(vk());
  auto y = d.upload(std::vector<float>(8, 3.f));
  d.rec().begin();
  d.rec().fill(y, 0);
  EXPECT_THROW(d.rec().begin(), hvk::Error);  // still recording
  d.rec().abandon();
  EXPECT_EQ(d.download(y, 8), std::vector<float>(8, 3.f));  // the fill never ran
  d.rec().begin();
  d.rec().fill(y, 0);
  d.rec().submit();
  EXPECT_EQ(d.download(y, 8), std::vector<float>(8, 0.f));
}

TEST(Engine, PipelineCacheReusesAndPersists) {
  const auto path = std::filesystem::temp_directory_path() / ("haptic_pc_" + std::to_string(getpid()));
  std::filesystem::remove(path);
  {
    hvk::PipelineCache pc(vk(), path.string());
    const auto& code = kernels::get("elementwise");
    const auto& p1 = pc.get("elementwise", code.code(), 3, 24, std::vector<uint32_t>{256, 0});
    const auto& p2 = pc.get("elementwise", code.code(), 3, 24, std::vector<uint32_t>{256, 0});
    const auto& p3 = pc.get("elementwise", code.code(), 3, 24, std::vector<uint32_t>{256, 2});
    EXPECT_EQ(&p1, &p2);
    EXPECT_NE(&p1, &p3);
    EXPECT_EQ(pc.size(), 2u);
  }
  EXPECT_TRUE(std::filesystem::exists(path));
  EXPECT_GT(std::filesystem::file_size(path), 0u);
  hvk::PipelineCache again(vk(), path.string());  // reads the file back without complaint
  std::filesystem::remove(path);
  EXPECT_THROW(kernels::get("no_such_kernel"), std::out_of_range);
}

TEST(Engine, ArenaReuseAndTransfersOfOddSizes) {
  hvk::Arena arena(vk(), 1 << 20);
  hvk::Transfer xfer(vk(), 4096);  // a small staging buffer forces chunked copies
  auto s1 = arena.alloc(12345);
  auto s2 = arena.alloc(3);
  EXPECT_NE(s1.buffer == s2.buffer ? s1.offset : 1, s2.offset);
  EXPECT_EQ(s2.offset % vk().limits().minStorageBufferOffsetAlignment, 0u);
  auto v = random_floats(10000, 3);
  auto big = arena.alloc(v.size() * 4);
  xfer.upload(big, v.data(), v.size() * 4);
  std::vector<float> back(v.size());
  xfer.download(big, back.data(), v.size() * 4);
  EXPECT_EQ(back, v);
  const auto used = arena.bytes_reserved();
  arena.reset();
  arena.alloc(12345);
  EXPECT_EQ(arena.bytes_reserved(), used);  // reset reuses the blocks
  EXPECT_THROW(arena.alloc(vk().limits().maxStorageBufferRange + 1ull), hvk::Error);
}

TEST(Engine, TimestampsLabelEveryDispatch) {
  if (!vk().info().timestamps) GTEST_SKIP() << "device has no timestamps";
  ops::Device d(vk());
  d.rec().set_profiling(true);
  auto a = d.zeros(1024);
  d.rec().begin();
  ops::scale(d.gpu(), a, 2.f, 1024, "first");
  ops::scale(d.gpu(), a, 2.f, 1024, "second");
  d.rec().submit();
  ASSERT_EQ(d.rec().timings().size(), 2u);
  EXPECT_EQ(d.rec().timings()[0].label, "first");
  EXPECT_GE(d.rec().timings()[1].us, 0.0);
}

}  // namespace
}  // namespace haptic::test
