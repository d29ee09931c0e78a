#pragma once
// Device memory: large blocks, each one VkBuffer, handed out as slices by an arena. Arenas are
// filled once and reset as a whole (the activations of a window reuse the same memory every
// window), so nothing is allocated on the hot path.
#include "engine/context.h"
#include "engine/memory_choice.h"

#include <cstdint>
#include <memory>
#include <vector>

namespace hvk {

// A range of one device buffer. `mapped` is non-null when the memory is mapped (lavapipe,
// integrated GPUs: see engine/memory_choice.h), so transfers can skip the staging copy.
struct Slice {
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceSize offset = 0;
  VkDeviceSize size = 0;
  void* mapped = nullptr;
  // The mapped memory is host-cached, so the host reads it at memory speed. Mapped but uncached
  // (a resizable BAR's VRAM, write-combined) is written directly but read back through the
  // host-cached readback staging: uncached reads across PCIe are tens of times slower.
  bool mapped_cached = false;
  explicit operator bool() const { return buffer != VK_NULL_HANDLE; }
  // A sub-range, in bytes from this slice's start.
  Slice sub(VkDeviceSize byte_offset, VkDeviceSize bytes) const;
};

// One buffer in the memory type engine/memory_choice.h picks for `use`. An allocation that does
// not fit the heap (or its budget) throws one hvk::Error naming the bytes needed and what the
// heap holds.
class Block {
 public:
  Block(const Context& ctx, VkDeviceSize size, MemoryUse use);
  ~Block();
  Block(const Block&) = delete;
  Block& operator=(const Block&) = delete;
  VkBuffer buffer() const { return buffer_; }
  VkDeviceSize size() const { return size_; }
  void* mapped() const { return mapped_; }
  bool host_cached() const { return cached_; }

 private:
  const Context& ctx_;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  VkDeviceSize size_ = 0;
  VkDeviceSize allocated_ = 0;  // the driver's size, counted against the heap's budget
  uint32_t heap_ = 0;
  void* mapped_ = nullptr;
  bool cached_ = false;
};

class Arena {
 public:
  // Blocks of at least `block_bytes`; a larger request gets a block of its own size.
  explicit Arena(const Context& ctx, VkDeviceSize block_bytes = 256ull << 20);
  Slice alloc(VkDeviceSize bytes);
  // Forgets every slice; the blocks are kept and refilled in the same order.
  void reset();
  VkDeviceSize bytes_reserved() const;  // device memory held by the blocks
  VkDeviceSize bytes_used() const { return used_; }

 private:
  const Context& ctx_;
  VkDeviceSize block_bytes_;
  VkDeviceSize align_;
  std::vector<std::unique_ptr<Block>> blocks_;
  size_t current_ = 0;
  VkDeviceSize cursor_ = 0;
  VkDeviceSize used_ = 0;
};

// Host <-> device copies. Mapped slices are copied directly; others go through a staging buffer
// (one for uploads, one for readbacks, each made when first needed) and a one-off submit. Both
// wait for completion, so they belong outside a window's recording (weights once, images
// before, outputs after).
class Transfer {
 public:
  explicit Transfer(const Context& ctx, VkDeviceSize staging_bytes = 64ull << 20);
  ~Transfer();
  Transfer(const Transfer&) = delete;
  Transfer& operator=(const Transfer&) = delete;
  void upload(const Slice& dst, const void* src, VkDeviceSize bytes);
  void download(const Slice& src, void* dst, VkDeviceSize bytes);

 private:
  void copy(VkBuffer from, VkDeviceSize from_off, VkBuffer to, VkDeviceSize to_off,
            VkDeviceSize bytes);
  Block& staging(MemoryUse use);
  const Context& ctx_;
  VkDeviceSize staging_bytes_;
  std::unique_ptr<Block> upload_, readback_;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
};

}  // namespace hvk
