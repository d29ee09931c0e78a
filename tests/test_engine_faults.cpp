// Device-memory faults (issue 8): a request beyond what the device can hold is a clear
// hvk::Error naming the size and the device, never a crash or a driver abort. The contexts here
// run without the validation layer on purpose: the requests are invalid by design (larger than
// maxStorageBufferRange or the heap), which the layer would rightly report.
#include "engine/memory.h"

#include <gtest/gtest.h>

#include <functional>
#include <string>

namespace {

hvk::ContextOptions quiet() {
  hvk::ContextOptions o;
  o.validate = false;
  return o;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const hvk::Error& e) {
    return e.what();
  }
  return "";
}

TEST(EngineFaults, SliceLargerThanMaxStorageBufferRange) {
  hvk::Context ctx(quiet());
  hvk::Arena arena(ctx);
  const VkDeviceSize too_big = VkDeviceSize(ctx.limits().maxStorageBufferRange) + 1;
  const std::string e = error_of([&] { arena.alloc(too_big); });
  EXPECT_NE(e.find("maxStorageBufferRange"), std::string::npos) << e;
  EXPECT_NE(e.find(std::to_string(too_big)), std::string::npos) << e;
  // The arena is still usable afterwards.
  EXPECT_TRUE(arena.alloc(1024));
}

TEST(EngineFaults, ArenaBeyondTheDeviceHeap) {
  hvk::Context ctx(quiet());
  const VkDeviceSize heap = ctx.info().device_local_bytes;
  ASSERT_GT(heap, 0u);
  hvk::Arena arena(ctx);
  const std::string e = error_of([&] { arena.alloc(heap + 1); });
  // Refused by whichever limit comes first: the largest buffer or the heap.
  EXPECT_TRUE(e.find("maxStorageBufferRange") != std::string::npos ||
              e.find("cannot allocate") != std::string::npos) << e;
  EXPECT_TRUE(arena.alloc(1024));
}

TEST(EngineFaults, BlockLargerThanTheHeap) {
  hvk::Context ctx(quiet());
  const VkDeviceSize heap = ctx.info().device_local_bytes;
  const std::string e =
      error_of([&] { hvk::Block b(ctx, heap + (VkDeviceSize(1) << 30), hvk::MemoryUse::device); });
  EXPECT_NE(e.find("cannot allocate"), std::string::npos) << e;
  EXPECT_NE(e.find(ctx.info().name), std::string::npos) << e;
  EXPECT_NE(e.find("--backend cpu"), std::string::npos) << e;
}

}  // namespace
