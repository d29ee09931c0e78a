// The memory-type choice (engine/memory_choice.h) against the memory tables of real devices,
// kept with their sources in tests/data/vulkan_memory/, and the choice wired into the engine:
// an allocation that does not fit is one error with the numbers, and device memory that may not
// be mapped takes the staging path.
#include "engine/memory.h"
#include "engine/memory_choice.h"
#include "tests/testutil.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace haptic::test {
namespace {

namespace fs = std::filesystem;
using hvk::MemoryUse;

struct Table {
  std::string name;
  VkPhysicalDeviceMemoryProperties props{};
  std::vector<VkDeviceSize> available;  // per heap, from the report's budget; empty when none
};

// ctest says where the sources are; run by hand, this file's path as the compiler saw it, which
// CMake gives relative to the folder the test program is built in.
fs::path data_dir() {
  const char* src = std::getenv("HAPTIC_SOURCE");
  const fs::path tests = src && *src ? fs::path(src) / "tests"
                                     : fs::read_symlink("/proc/self/exe").parent_path() /
                                           fs::path(__FILE__).parent_path();
  return tests / "data" / "vulkan_memory";
}

// A size as the report gives it: bytes, or the "6144 MiB" / "7.75 GiB" a DXVK log prints.
VkDeviceSize bytes_of(const nlohmann::json& v) {
  if (v.is_number()) return v.get<VkDeviceSize>();
  const std::string s = v.get<std::string>();
  const double n = std::stod(s);
  const double unit = s.find("GiB") != std::string::npos ? double(1ull << 30)
                      : s.find("MiB") != std::string::npos ? double(1ull << 20)
                                                           : 1.0;
  return VkDeviceSize(std::llround(n * unit));
}

Table load(const std::string& file) {
  std::ifstream in(data_dir() / file);
  if (!in) throw std::runtime_error("missing test table " + (data_dir() / file).string());
  const auto j = nlohmann::json::parse(in);
  Table t;
  t.name = j.at("device").get<std::string>();
  EXPECT_FALSE(j.at("source").get<std::string>().empty()) << file;
  const auto& heaps = j.at("memoryHeaps");
  const auto& types = j.at("memoryTypes");
  t.props.memoryHeapCount = uint32_t(heaps.size());
  t.props.memoryTypeCount = uint32_t(types.size());
  bool budgets = true;
  for (size_t i = 0; i < heaps.size(); ++i) {
    t.props.memoryHeaps[i].size = bytes_of(heaps[i].at("size"));
    t.props.memoryHeaps[i].flags = heaps[i].at("flags").get<uint32_t>();
    budgets = budgets && heaps[i].contains("budget");
  }
  for (size_t i = 0; i < types.size(); ++i) {
    t.props.memoryTypes[i].heapIndex = types[i].at("heapIndex").get<uint32_t>();
    t.props.memoryTypes[i].propertyFlags = types[i].at("propertyFlags").get<uint32_t>();
  }
  if (budgets)
    for (const auto& h : heaps)
      t.available.push_back(bytes_of(h.at("budget")) -
                            (h.contains("usage") ? bytes_of(h.at("usage")) : 0));
  return t;
}

hvk::MemoryChoice pick(const Table& t, MemoryUse use, VkDeviceSize bytes = 64ull << 20,
                       bool forbid_mapping = false, bool with_budget = false) {
  hvk::MemoryRequest r;
  r.use = use;
  r.bytes = bytes;
  r.forbid_device_mapping = forbid_mapping;
  return hvk::choose_memory(t.props, with_budget ? std::span<const VkDeviceSize>(t.available)
                                                 : std::span<const VkDeviceSize>(),
                            r);
}

VkMemoryPropertyFlags flags(const Table& t, const hvk::MemoryChoice& c) {
  return t.props.memoryTypes[c.type].propertyFlags;
}

constexpr VkMemoryPropertyFlags kDL = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
constexpr VkMemoryPropertyFlags kHost =
    VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
constexpr VkMemoryPropertyFlags kCached = VK_MEMORY_PROPERTY_HOST_CACHED_BIT;
constexpr VkDeviceSize MiB = 1ull << 20, GiB = 1ull << 30;

// Properties every table must give: device data in the largest device-local heap, host access
// only to host-visible coherent memory, never lazily allocated or protected memory.
TEST(MemoryChoice, EveryTableKeepsTheInvariants) {
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(data_dir())) {
    if (e.path().extension() != ".json") continue;
    ++n;
    const Table t = load(e.path().filename().string());
    SCOPED_TRACE(t.name);
    VkDeviceSize biggest = 0;
    for (uint32_t h = 0; h < t.props.memoryHeapCount; ++h)
      if (t.props.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
        biggest = std::max(biggest, t.props.memoryHeaps[h].size);
    for (bool forbid : {false, true}) {
      const auto d = pick(t, MemoryUse::device, 64 * MiB, forbid);
      ASSERT_TRUE(d.fits) << d.why;
      EXPECT_TRUE(flags(t, d) & kDL);
      EXPECT_EQ(t.props.memoryHeaps[d.heap].size, biggest);
      if (forbid) {
        EXPECT_FALSE(d.map);
      }
      if (d.map) {
        EXPECT_EQ(flags(t, d) & kHost, kHost);
      }
    }
    for (MemoryUse u : {MemoryUse::upload, MemoryUse::readback}) {
      const auto s = pick(t, u);
      ASSERT_TRUE(s.fits) << s.why;
      EXPECT_TRUE(s.map);
      EXPECT_EQ(flags(t, s) & kHost, kHost);
    }
    for (MemoryUse u : {MemoryUse::device, MemoryUse::upload, MemoryUse::readback})
      EXPECT_FALSE(flags(t, pick(t, u)) &
                   (VK_MEMORY_PROPERTY_LAZILY_ALLOCATED_BIT | VK_MEMORY_PROPERTY_PROTECTED_BIT));
  }
  EXPECT_GE(n, 10u) << data_dir();
}

TEST(MemoryChoice, NvidiaWithoutResizableBar) {
  const Table t = load("nvidia_geforce_gtx_1060.json");
  // Weights in the 6 GiB device-local heap, never the 246 MiB BAR type (10) the old
  // "first DEVICE_LOCAL|HOST_VISIBLE" rule picked.
  const auto w = pick(t, MemoryUse::device, 2500 * MiB);
  ASSERT_TRUE(w.fits) << w.why;
  EXPECT_EQ(w.type, 7u);
  EXPECT_EQ(w.heap, 0u);
  EXPECT_FALSE(w.map);
  // Staging in system memory (heap 1): uploads write-combined, readbacks host-cached.
  const auto up = pick(t, MemoryUse::upload);
  EXPECT_EQ(up.type, 8u);
  EXPECT_EQ(up.heap, 1u);
  const auto rb = pick(t, MemoryUse::readback);
  EXPECT_EQ(rb.type, 9u);
  EXPECT_TRUE(flags(t, rb) & kCached);
  // More than the card holds: one answer with the numbers, no spill into system memory.
  const auto big = pick(t, MemoryUse::device, 7 * GiB);
  EXPECT_FALSE(big.fits);
  EXPECT_EQ(big.heap, 0u);
  EXPECT_EQ(big.available, 6144 * MiB);
  EXPECT_NE(big.why.find(std::to_string(7 * GiB)), std::string::npos) << big.why;
  EXPECT_NE(big.why.find("6144.0 MiB"), std::string::npos) << big.why;
}

TEST(MemoryChoice, AmdDiscreteWith256MiBDeviceLocalHostVisibleHeap) {
  for (const char* file : {"amd_radeon_rx_580_radv.json", "amd_radv_polaris10_2022.json"}) {
    const Table t = load(file);
    SCOPED_TRACE(t.name);
    const auto w = pick(t, MemoryUse::device, 2500 * MiB);
    ASSERT_TRUE(w.fits) << w.why;
    EXPECT_EQ(w.type, 0u);
    EXPECT_EQ(w.heap, 0u);
    EXPECT_FALSE(w.map);
    const auto up = pick(t, MemoryUse::upload);
    EXPECT_EQ(up.heap, 1u);
    EXPECT_EQ(flags(t, up), kHost);  // system memory, uncached: not the 256 MiB heap
    const auto rb = pick(t, MemoryUse::readback);
    EXPECT_EQ(rb.heap, 1u);
    EXPECT_EQ(flags(t, rb), kHost | kCached);
  }
  const Table rx = load("amd_radeon_rx_580_radv.json");
  EXPECT_EQ(pick(rx, MemoryUse::upload).type, 2u);
  EXPECT_EQ(pick(rx, MemoryUse::readback).type, 5u);
}

TEST(MemoryChoice, AmdDiscreteWithResizableBar) {
  const Table t = load("amd_radv_sienna_cichlid_rebar.json");
  // The host-visible device-local type (2) is in the 16 GiB VRAM heap itself: mapping the weights
  // costs nothing, so they are mapped and uploaded without staging.
  const auto w = pick(t, MemoryUse::device, 2500 * MiB);
  ASSERT_TRUE(w.fits) << w.why;
  EXPECT_EQ(w.type, 2u);
  EXPECT_EQ(w.heap, 1u);
  EXPECT_TRUE(w.map);
  // Forbidden to map: the plain device-local type of the same heap.
  const auto g = pick(t, MemoryUse::device, 2500 * MiB, true);
  EXPECT_EQ(g.type, 0u);
  EXPECT_FALSE(g.map);
  // Staging stays in system memory; AMD's device-coherent types (4-7) are never taken.
  EXPECT_EQ(pick(t, MemoryUse::upload).type, 1u);
  EXPECT_EQ(pick(t, MemoryUse::readback).type, 3u);
}

TEST(MemoryChoice, NvidiaWithResizableBar) {
  const Table t = load("nvidia_geforce_rtx_3090_rebar.json");
  ASSERT_EQ(t.props.memoryHeapCount, 2u);  // no small BAR heap: the BAR covers all of VRAM
  // The host-visible device-local type (4) is in the 24340 MiB VRAM heap itself: device data is
  // mapped there, so Transfer writes and reads it directly, without a staging copy.
  const auto w = pick(t, MemoryUse::device, 2500 * MiB);
  ASSERT_TRUE(w.fits) << w.why;
  EXPECT_EQ(w.type, 4u);
  EXPECT_EQ(w.heap, 0u);
  EXPECT_TRUE(w.map);
  EXPECT_EQ(flags(t, w), kDL | kHost);
  EXPECT_EQ(w.available, 24340 * MiB);
  EXPECT_FALSE(w.from_budget);
  // Forbidden to map: the plain device-local type (1) of the same heap.
  const auto g = pick(t, MemoryUse::device, 2500 * MiB, true);
  ASSERT_TRUE(g.fits) << g.why;
  EXPECT_EQ(g.type, 1u);
  EXPECT_EQ(g.heap, 0u);
  EXPECT_FALSE(g.map);
  // Staging, where it is used, stays in system memory (heap 1) although VRAM is host-visible:
  // uploads the uncached write-combined type (2), readbacks the host-cached one (3), never the
  // device-local type 4.
  const auto up = pick(t, MemoryUse::upload);
  ASSERT_TRUE(up.fits) << up.why;
  EXPECT_EQ(up.type, 2u);
  EXPECT_EQ(up.heap, 1u);
  EXPECT_EQ(flags(t, up), kHost);
  const auto rb = pick(t, MemoryUse::readback);
  ASSERT_TRUE(rb.fits) << rb.why;
  EXPECT_EQ(rb.type, 3u);
  EXPECT_EQ(rb.heap, 1u);
  EXPECT_EQ(flags(t, rb), kHost | kCached);
  // More than the card holds: refused with the numbers, no spill into the 65484 MiB system heap.
  const auto big = pick(t, MemoryUse::device, 25 * GiB);
  EXPECT_FALSE(big.fits);
  EXPECT_EQ(big.heap, 0u);
  EXPECT_EQ(big.type, 4u);  // the best candidate is reported
  EXPECT_EQ(big.available, 24340 * MiB);
  EXPECT_NE(big.why.find(std::to_string(25 * GiB)), std::string::npos) << big.why;
  EXPECT_NE(big.why.find("24340.0 MiB"), std::string::npos) << big.why;
  EXPECT_NE(big.why.find("device-local"), std::string::npos) << big.why;
}

TEST(MemoryChoice, NvidiaWithResizableBarUnderABudget) {
  // The log has no VK_EXT_memory_budget figures; these are the caller's, per heap, as the engine
  // passes them (budget minus usage, less what it allocated since).
  const Table t = load("nvidia_geforce_rtx_3090_rebar.json");
  ASSERT_TRUE(t.available.empty());
  const std::vector<VkDeviceSize> left = {2 * GiB, 60 * GiB};
  hvk::MemoryRequest r{MemoryUse::device, 1 * GiB};
  const auto ok = hvk::choose_memory(t.props, left, r);
  ASSERT_TRUE(ok.fits) << ok.why;
  EXPECT_EQ(ok.type, 4u);
  EXPECT_TRUE(ok.map);
  EXPECT_TRUE(ok.from_budget);
  EXPECT_EQ(ok.available, 2 * GiB);
  // Within the heap but beyond its budget: refused, and no device-local type of another heap
  // (there is none) nor system memory is taken instead.
  r.bytes = 3 * GiB;
  const auto over = hvk::choose_memory(t.props, left, r);
  EXPECT_FALSE(over.fits);
  EXPECT_EQ(over.heap, 0u);
  EXPECT_TRUE(over.from_budget);
  EXPECT_EQ(over.available, 2 * GiB);
  EXPECT_NE(over.why.find("budget"), std::string::npos) << over.why;
  EXPECT_NE(over.why.find(std::to_string(2 * GiB)), std::string::npos) << over.why;
  EXPECT_TRUE(pick(t, MemoryUse::device, 3 * GiB).fits);  // without the budget the heap holds it
  // Upload staging with the system heap's budget spent moves to the next candidate with room:
  // the host-visible type 4 in VRAM (the uncached and cached system types share heap 1).
  std::vector<VkDeviceSize> full = left;
  full[1] = 0;
  hvk::MemoryRequest s{MemoryUse::upload, 64 * MiB};
  const auto moved = hvk::choose_memory(t.props, full, s);
  ASSERT_TRUE(moved.fits) << moved.why;
  EXPECT_EQ(moved.type, 4u);
  EXPECT_EQ(moved.heap, 0u);
  EXPECT_TRUE(moved.map);
  // Readback staging likewise: cached system memory first, VRAM only when heap 1 is full.
  s.use = MemoryUse::readback;
  EXPECT_EQ(hvk::choose_memory(t.props, left, s).type, 3u);
  EXPECT_EQ(hvk::choose_memory(t.props, full, s).type, 4u);
  // The budget a type's heap index is beyond is not known, so that heap's size is the limit.
  const std::vector<VkDeviceSize> only_vram = {2 * GiB};
  const auto sys = hvk::choose_memory(t.props, only_vram, s);
  ASSERT_TRUE(sys.fits) << sys.why;
  EXPECT_EQ(sys.type, 3u);
  EXPECT_FALSE(sys.from_budget);
  EXPECT_EQ(sys.available, 65484 * MiB);
}

TEST(MemoryChoice, BudgetSmallerThanTheRequest) {
  // The RX 580's log: heap 0 is 7.75 GiB with 7.11 GiB left in its budget.
  const Table t = load("amd_radeon_rx_580_radv.json");
  ASSERT_EQ(t.available.size(), 3u);
  EXPECT_TRUE(pick(t, MemoryUse::device, 7 * GiB, false, true).fits);
  const auto c = pick(t, MemoryUse::device, VkDeviceSize(7.5 * GiB), false, true);
  EXPECT_FALSE(c.fits);  // fits the heap, not the budget
  EXPECT_TRUE(pick(t, MemoryUse::device, VkDeviceSize(7.5 * GiB)).fits);
  EXPECT_TRUE(c.from_budget);
  EXPECT_EQ(c.available, t.available[0]);
  EXPECT_NE(c.why.find(std::to_string(VkDeviceSize(7.5 * GiB))), std::string::npos) << c.why;
  EXPECT_NE(c.why.find(std::to_string(t.available[0])), std::string::npos) << c.why;
  EXPECT_NE(c.why.find("budget"), std::string::npos) << c.why;
  // Staging that does not fit its best heap moves to the next that has room: here the 123 MiB
  // left of the BAR heap is the only host-visible memory outside a full system heap.
  std::vector<VkDeviceSize> full = t.available;
  full[1] = 0;
  hvk::MemoryRequest r{MemoryUse::upload, 64 * MiB};
  const auto moved = hvk::choose_memory(t.props, full, r);
  ASSERT_TRUE(moved.fits) << moved.why;
  EXPECT_EQ(moved.heap, 2u);
  r.bytes = 200 * MiB;
  EXPECT_FALSE(hvk::choose_memory(t.props, full, r).fits);
}

TEST(MemoryChoice, IntegratedAndCpuDevicesMapDeviceMemory) {
  for (const char* file : {"intel_uhd_630_mesa.json", "lavapipe.json", "swiftshader.json"}) {
    const Table t = load(file);
    SCOPED_TRACE(t.name);
    // One memory, one type: device data mapped, so transfers need no staging (today's lavapipe
    // behaviour); the staging types are the same type.
    const auto w = pick(t, MemoryUse::device);
    EXPECT_EQ(w.type, 0u);
    EXPECT_TRUE(w.map);
    EXPECT_EQ(pick(t, MemoryUse::upload).type, 0u);
    EXPECT_EQ(pick(t, MemoryUse::readback).type, 0u);
    // Forbidden to map (the GPU profile): same memory, taken through staging.
    const auto g = pick(t, MemoryUse::device, 64 * MiB, true);
    EXPECT_EQ(g.type, 0u);
    EXPECT_FALSE(g.map);
  }
  const Table lvp = load("lavapipe.json");
  const auto big = pick(lvp, MemoryUse::device, 3 * GiB);
  EXPECT_FALSE(big.fits);
  EXPECT_NE(big.why.find("holds " + std::to_string(2 * GiB) + " bytes"), std::string::npos)
      << big.why;
}

TEST(MemoryChoice, AppleThroughMoltenVK) {
  const Table t = load("apple_m1_moltenvk.json");
  // Unified memory: device data in the shared, coherent, cached type (1), not the private one
  // (0) that would need staging, nor the non-coherent one (2) the engine would have to flush.
  const auto w = pick(t, MemoryUse::device);
  EXPECT_EQ(w.type, 1u);
  EXPECT_TRUE(w.map);
  EXPECT_EQ(pick(t, MemoryUse::device, 64 * MiB, true).type, 0u);  // private when unmapped
  EXPECT_EQ(pick(t, MemoryUse::upload).type, 1u);
  EXPECT_EQ(pick(t, MemoryUse::readback).type, 1u);
  // Its budget (10.67 GiB of 16 GiB) is the limit when the caller passes it.
  EXPECT_TRUE(pick(t, MemoryUse::device, 12 * GiB).fits);
  const auto c = pick(t, MemoryUse::device, 12 * GiB, false, true);
  EXPECT_FALSE(c.fits);
  EXPECT_EQ(c.available, 11453251584ull - 65536ull);
}

TEST(MemoryChoice, MaliHasNoCoherentCachedType) {
  const Table t = load("arm_mali_g52_vortek.json");
  // Type 1 is cached but not coherent, type 2 lazily allocated: everything lands in type 0.
  for (MemoryUse u : {MemoryUse::device, MemoryUse::upload, MemoryUse::readback}) {
    const auto c = pick(t, u);
    EXPECT_EQ(c.type, 0u) << hvk::memory_use_name(u);
    EXPECT_TRUE(c.map);
  }
}

TEST(MemoryChoice, AmdApuWithA256MiBCarveOut) {
  const Table t = load("amd_ryzen_7950x_igpu_windows.json");
  // AMD's device-coherent/uncached types (4-7) are never taken: they are debugging memory.
  const auto w = pick(t, MemoryUse::device);
  EXPECT_EQ(w.type, 0u);
  EXPECT_FALSE(w.map);  // heap 0 has no host-visible type; heap 2's is another 256 MiB window
  EXPECT_EQ(pick(t, MemoryUse::upload).type, 1u);
  EXPECT_EQ(pick(t, MemoryUse::readback).type, 3u);
  // The driver calls only 256 MiB device-local; a model of gigabytes is then refused with the
  // numbers (the 15 GiB of system memory the iGPU reads just as fast is not used for device
  // data: see the report on issue 23).
  const auto big = pick(t, MemoryUse::device, 2500 * MiB);
  EXPECT_FALSE(big.fits);
  EXPECT_NE(big.why.find("256.0 MiB"), std::string::npos) << big.why;
}

TEST(MemoryChoice, BufferTypeBitsAreRespected) {
  const Table t = load("nvidia_geforce_gtx_1060.json");
  hvk::MemoryRequest r{MemoryUse::readback, MiB};
  r.type_bits = ~(1u << 9);  // the cached type is not allowed for this buffer
  EXPECT_EQ(hvk::choose_memory(t.props, {}, r).type, 8u);
  r.type_bits = 1u << 7;  // only device-local memory: nothing to stage through
  const auto c = hvk::choose_memory(t.props, {}, r);
  EXPECT_FALSE(c.fits);
  EXPECT_NE(c.why.find("no memory type"), std::string::npos) << c.why;
}

// The choice wired in: on this machine's device (lavapipe or SwiftShader), by default device
// memory is mapped as before (not under the GPU profile); forbidden to map, the same arena and
// transfers go through the upload and readback staging buffers, in chunks of a small staging
// size.
TEST(MemoryChoiceEngine, DeviceMemoryMappedByDefaultOnCpuDevices) {
  if (vk().info().type != "cpu" && vk().info().type != "integrated")
    GTEST_SKIP() << "a " << vk().info().type << " device maps device memory only with a big BAR";
  hvk::Arena arena(vk(), 1 << 20);
  if (vk().forbid_device_mapping())  // HAPTIC_VK_PROFILE=gpu
    EXPECT_EQ(arena.alloc(100).mapped, nullptr);
  else
    EXPECT_NE(arena.alloc(100).mapped, nullptr);
}

TEST(MemoryChoiceEngine, UnmappedDeviceMemoryGoesThroughStaging) {
  hvk::ContextOptions o;
  o.forbid_device_mapping = true;
  hvk::Context ctx(o);
  hvk::Arena arena(ctx, 1 << 20);
  hvk::Transfer xfer(ctx, 4096);
  const auto v = random_floats(10001, 7);
  const VkDeviceSize bytes = v.size() * 4;
  auto a = arena.alloc(3);
  auto b = arena.alloc(bytes);
  EXPECT_EQ(a.mapped, nullptr);
  EXPECT_EQ(b.mapped, nullptr);
  xfer.upload(b, v.data(), bytes);
  std::vector<float> back(v.size());
  xfer.download(b, back.data(), bytes);
  EXPECT_EQ(back, v);
  const char three[3] = {'a', 'b', 'c'};
  char got[3] = {};
  xfer.upload(a, three, 3);
  xfer.download(a, got, 3);
  EXPECT_EQ(std::string(got, 3), "abc");
}

TEST(MemoryChoiceEngine, BeyondTheHeapIsOneErrorWithTheNumbers) {
  hvk::ContextOptions o;
  o.validate = false;  // the request is invalid by design
  hvk::Context ctx(o);
  VkDeviceSize heap = 0;  // the main device-local heap, where device data goes
  for (uint32_t h = 0; h < ctx.memory().memoryHeapCount; ++h)
    if (ctx.memory().memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
      heap = std::max(heap, ctx.memory().memoryHeaps[h].size);
  std::string e;
  try {
    hvk::Block blk(ctx, heap + GiB, MemoryUse::device);
  } catch (const hvk::OutOfDeviceMemory& err) {  // the type a caller retries with less on
    e = err.what();
  }
  EXPECT_NE(e.find("cannot allocate"), std::string::npos) << e;
  // What the heap holds, or (where the driver gives budgets) what is left of it.
  EXPECT_TRUE(e.find("holds " + std::to_string(heap)) != std::string::npos ||
              e.find("left in its budget") != std::string::npos) << e;
  EXPECT_NE(e.find(ctx.info().name), std::string::npos) << e;
}

}  // namespace
}  // namespace haptic::test
