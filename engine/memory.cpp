#include "engine/memory.h"

#include "engine/coverage.h"

#include <algorithm>
#include <cstring>

namespace hvk {

Slice Slice::sub(VkDeviceSize byte_offset, VkDeviceSize bytes) const {
  if (byte_offset + bytes > size) throw Error("Slice::sub out of range");
  Slice s = *this;
  s.offset += byte_offset;
  s.size = bytes;
  if (mapped) s.mapped = static_cast<char*>(mapped) + byte_offset;
  return s;
}

Block::Block(const Context& ctx, VkDeviceSize size, MemoryUse use) : ctx_(ctx), size_(size) {
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.size = size;
  // Texel-buffer use lets a kernel read a buffer through a view (recorder.h: in_texels).
  bi.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT |
             VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
             VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  bi.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  HVK_CHECK(vkCreateBuffer(ctx.device(), &bi, nullptr, &buffer_));
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(ctx.device(), buffer_, &req);
  MemoryRequest want;
  want.use = use;
  want.bytes = req.size;
  want.type_bits = req.memoryTypeBits;
  want.forbid_device_mapping = ctx.forbid_device_mapping();
  const std::vector<VkDeviceSize> left = ctx.heap_available();
  const MemoryChoice choice = choose_memory(ctx.memory(), left, want);
  // A request beyond the heap or its budget is refused here rather than tried: some drivers
  // (CPU devices) would still reserve it from the system, others fail late or page.
  VkResult r = VK_ERROR_OUT_OF_DEVICE_MEMORY;
  if (choice.fits) {
    VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    ai.allocationSize = req.size;
    ai.memoryTypeIndex = choice.type;
    r = vkAllocateMemory(ctx.device(), &ai, nullptr, &memory_);
  }
  if (r != VK_SUCCESS) {
    vkDestroyBuffer(ctx.device(), buffer_, nullptr);
    const std::string what =
        choice.fits ? std::string(result_name(r)) + " from heap " + std::to_string(choice.heap) +
                          " (" + std::to_string(choice.available) + " bytes " +
                          (choice.from_budget ? "left in its budget)" : "in the heap)")
                    : choice.why;
    const std::string msg = "cannot allocate " + std::to_string(size >> 20) + " MiB of Vulkan memory on '" +
                            ctx.info().name + "': " + what + "; try fp16 weights, a smaller batch, or " +
                            "--backend cpu";
    if (!choice.fits || r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY)
      throw OutOfDeviceMemory(msg);
    throw Error(msg);
  }
  HVK_CHECK(vkBindBufferMemory(ctx.device(), buffer_, memory_, 0));
  heap_ = choice.heap;
  allocated_ = req.size;
  ctx.count_allocation(heap_, allocated_, false);
  if (choice.map) HVK_CHECK(vkMapMemory(ctx.device(), memory_, 0, VK_WHOLE_SIZE, 0, &mapped_));
  cached_ = ctx.memory().memoryTypes[choice.type].propertyFlags & VK_MEMORY_PROPERTY_HOST_CACHED_BIT;
  coverage_note::memory(memory_use_name(use), choice.type, ctx.memory().memoryTypes[choice.type].propertyFlags);
}

Block::~Block() {
  if (mapped_) vkUnmapMemory(ctx_.device(), memory_);
  vkDestroyBuffer(ctx_.device(), buffer_, nullptr);
  vkFreeMemory(ctx_.device(), memory_, nullptr);
  ctx_.count_allocation(heap_, allocated_, true);
}

Arena::Arena(const Context& ctx, VkDeviceSize block_bytes)
    : ctx_(ctx),
      block_bytes_(block_bytes),
      align_(std::max<VkDeviceSize>(ctx.limits().minStorageBufferOffsetAlignment, 16)) {}

Slice Arena::alloc(VkDeviceSize bytes) {
  bytes = std::max<VkDeviceSize>(bytes, 4);
  if (bytes > ctx_.limits().maxStorageBufferRange)
    throw Error("a single buffer of " + std::to_string(bytes) + " bytes exceeds the device's "
                "maxStorageBufferRange of " + std::to_string(ctx_.limits().maxStorageBufferRange));
  auto aligned = [&](VkDeviceSize x) { return (x + align_ - 1) / align_ * align_; };
  while (current_ < blocks_.size()) {
    VkDeviceSize start = aligned(cursor_);
    if (start + bytes <= blocks_[current_]->size()) {
      cursor_ = start + bytes;
      used_ += bytes;
      Block& b = *blocks_[current_];
      void* m = b.mapped() ? static_cast<char*>(b.mapped()) + start : nullptr;
      return Slice{b.buffer(), start, bytes, m, m && b.host_cached()};
    }
    ++current_;
    cursor_ = 0;
  }
  // A whole block where it fits, else one of the request's own size: near the end of a small
  // heap the request may fit where a block does not.
  try {
    blocks_.push_back(std::make_unique<Block>(ctx_, std::max(bytes, block_bytes_), MemoryUse::device));
  } catch (const OutOfDeviceMemory&) {
    if (bytes >= block_bytes_) throw;
    blocks_.push_back(std::make_unique<Block>(ctx_, bytes, MemoryUse::device));
  }
  current_ = blocks_.size() - 1;
  cursor_ = 0;
  return alloc(bytes);
}

void Arena::reset() {
  current_ = 0;
  cursor_ = 0;
  used_ = 0;
}

VkDeviceSize Arena::bytes_reserved() const {
  VkDeviceSize s = 0;
  for (auto& b : blocks_) s += b->size();
  return s;
}

Transfer::Transfer(const Context& ctx, VkDeviceSize staging_bytes)
    : ctx_(ctx), staging_bytes_(staging_bytes) {
  ctx.create_command_buffer(&pool_, &cmd_);
}

Block& Transfer::staging(MemoryUse use) {
  std::unique_ptr<Block>& b = use == MemoryUse::upload ? upload_ : readback_;
  if (!b) b = std::make_unique<Block>(ctx_, staging_bytes_, use);
  return *b;
}

Transfer::~Transfer() { vkDestroyCommandPool(ctx_.device(), pool_, nullptr); }

void Transfer::copy(VkBuffer from, VkDeviceSize from_off, VkBuffer to, VkDeviceSize to_off,
                    VkDeviceSize bytes) {
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  HVK_CHECK(vkResetCommandBuffer(cmd_, 0));
  HVK_CHECK(vkBeginCommandBuffer(cmd_, &bi));
  VkBufferCopy region{from_off, to_off, bytes};
  vkCmdCopyBuffer(cmd_, from, to, 1, &region);
  HVK_CHECK(vkEndCommandBuffer(cmd_));
  ctx_.submit_and_wait(cmd_);
}

void Transfer::upload(const Slice& dst, const void* src, VkDeviceSize bytes) {
  if (bytes > dst.size) throw Error("upload larger than its destination slice");
  coverage_note::transfer(true, !dst.mapped);
  if (dst.mapped) {
    std::memcpy(dst.mapped, src, bytes);
    return;
  }
  const char* p = static_cast<const char*>(src);
  Block& staging = this->staging(MemoryUse::upload);
  for (VkDeviceSize done = 0; done < bytes;) {
    VkDeviceSize n = std::min(bytes - done, staging.size());
    std::memcpy(staging.mapped(), p + done, n);
    copy(staging.buffer(), 0, dst.buffer, dst.offset + done, n);
    done += n;
  }
}

void Transfer::download(const Slice& src, void* dst, VkDeviceSize bytes) {
  if (bytes > src.size) throw Error("download larger than its source slice");
  coverage_note::transfer(false, !(src.mapped && src.mapped_cached));
  if (src.mapped && src.mapped_cached) {
    std::memcpy(dst, src.mapped, bytes);
    return;
  }
  char* p = static_cast<char*>(dst);
  Block& staging = this->staging(MemoryUse::readback);
  for (VkDeviceSize done = 0; done < bytes;) {
    VkDeviceSize n = std::min(bytes - done, staging.size());
    copy(src.buffer, src.offset + done, staging.buffer(), 0, n);
    std::memcpy(p + done, staging.mapped(), n);
    done += n;
  }
}

}  // namespace hvk
