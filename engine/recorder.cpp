#include "engine/recorder.h"

#include "engine/coverage.h"

#include <algorithm>

namespace hvk {

namespace {
constexpr uint32_t kSetsPerPool = 512;
constexpr uint32_t kBindingsPerSet = 8;  // pool sizing only; a set may use fewer or more
constexpr uint32_t kTexelBindingsPerSet = 2;

template <class R>
bool overlaps(VkBuffer b, VkDeviceSize lo, VkDeviceSize hi, const std::vector<R>& ranges) {
  for (const auto& r : ranges)
    if (r.buffer == b && lo < r.end && r.begin < hi) return true;
  return false;
}
}  // namespace

Recorder::Recorder(const Context& ctx) : ctx_(ctx) {
  ctx.create_command_buffer(&pool_, &cmd_);
}

Recorder::~Recorder() {
  destroy_views();
  for (VkDescriptorPool p : set_pools_) vkDestroyDescriptorPool(ctx_.device(), p, nullptr);
  if (queries_) vkDestroyQueryPool(ctx_.device(), queries_, nullptr);
  vkDestroyCommandPool(ctx_.device(), pool_, nullptr);
}

void Recorder::begin() {
  if (recording_) throw Error("Recorder::begin while recording");
  HVK_CHECK(vkResetCommandBuffer(cmd_, 0));
  for (VkDescriptorPool p : set_pools_) HVK_CHECK(vkResetDescriptorPool(ctx_.device(), p, 0));
  destroy_views();
  set_pool_ = 0;
  sets_in_pool_ = 0;
  pending_reads_.clear();
  pending_writes_.clear();
  dispatches_ = barriers_ = 0;
  labels_.clear();
  timings_.clear();
  queries_used_ = 0;
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  HVK_CHECK(vkBeginCommandBuffer(cmd_, &bi));
  if (profiling_) {
    if (!queries_) {
      query_capacity_ = 8192;
      VkQueryPoolCreateInfo qi{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
      qi.queryType = VK_QUERY_TYPE_TIMESTAMP;
      qi.queryCount = query_capacity_;
      HVK_CHECK(vkCreateQueryPool(ctx_.device(), &qi, nullptr, &queries_));
    }
    vkCmdResetQueryPool(cmd_, queries_, 0, query_capacity_);
    stamp(nullptr);
  }
  recording_ = true;
}

void Recorder::barrier() {
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT |
                     VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  VkPipelineStageFlags stages = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
  vkCmdPipelineBarrier(cmd_, stages, stages, 0, 1, &mb, 0, nullptr, 0, nullptr);
  pending_reads_.clear();
  pending_writes_.clear();
  ++barriers_;
}

void Recorder::access(const std::vector<Binding>& bs) {
  bool hazard = false;
  for (const Binding& b : bs) {
    VkDeviceSize lo = b.slice.offset, hi = b.slice.offset + b.slice.size;
    if (overlaps(b.slice.buffer, lo, hi, pending_writes_) ||
        (b.write && overlaps(b.slice.buffer, lo, hi, pending_reads_))) {
      hazard = true;
      break;
    }
  }
  if (hazard) barrier();
  for (const Binding& b : bs) {
    Range r{b.slice.buffer, b.slice.offset, b.slice.offset + b.slice.size};
    (b.write ? pending_writes_ : pending_reads_).push_back(r);
  }
}

VkDescriptorSet Recorder::allocate_set(const Pipeline& p) {
  if (set_pool_ < set_pools_.size() && sets_in_pool_ + 1 > kSetsPerPool) {
    ++set_pool_;
    sets_in_pool_ = 0;
  }
  if (set_pool_ == set_pools_.size()) {
    const VkDescriptorPoolSize sizes[2] = {
        {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kSetsPerPool * kBindingsPerSet},
        {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, kSetsPerPool * kTexelBindingsPerSet}};
    VkDescriptorPoolCreateInfo ci{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    ci.maxSets = kSetsPerPool;
    ci.poolSizeCount = 2;
    ci.pPoolSizes = sizes;
    VkDescriptorPool pool;
    HVK_CHECK(vkCreateDescriptorPool(ctx_.device(), &ci, nullptr, &pool));
    set_pools_.push_back(pool);
    sets_in_pool_ = 0;
  }
  VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  ai.descriptorPool = set_pools_[set_pool_];
  ai.descriptorSetCount = 1;
  ai.pSetLayouts = &p.set_layout;
  VkDescriptorSet set;
  VkResult r = vkAllocateDescriptorSets(ctx_.device(), &ai, &set);
  if (r == VK_ERROR_OUT_OF_POOL_MEMORY || r == VK_ERROR_FRAGMENTED_POOL) {
    sets_in_pool_ = kSetsPerPool;  // move on to a fresh pool
    return allocate_set(p);
  }
  HVK_CHECK(r);
  ++sets_in_pool_;
  return set;
}

void Recorder::destroy_views() {
  for (const auto& [key, v] : views_) vkDestroyBufferView(ctx_.device(), v, nullptr);
  views_.clear();
}

VkBufferView Recorder::texel_view(const Pipeline& p, const Binding& b) {
  const VkDeviceSize texel = b.texels == VK_FORMAT_R32G32B32A32_SFLOAT   ? 16
                             : b.texels == VK_FORMAT_R16G16B16A16_SFLOAT ? 8
                             : b.texels == VK_FORMAT_R32_SFLOAT          ? 4
                             : b.texels == VK_FORMAT_R16_SFLOAT          ? 2
                                                                          : 0;
  if (!texel) throw Error("shader " + p.name + ": texel buffers of format " +
                          std::to_string(int(b.texels)) + " are not supported here");
  const auto& lim = ctx_.limits();
  if (b.slice.offset % lim.minTexelBufferOffsetAlignment)
    throw Error("shader " + p.name + ": texel buffer at offset " + std::to_string(b.slice.offset) +
                ", the device needs a multiple of " +
                std::to_string(lim.minTexelBufferOffsetAlignment));
  // Whole texels only (the view's range must be a multiple of one).
  const VkDeviceSize range = b.slice.size / texel * texel;
  if (range == 0 || range / texel > lim.maxTexelBufferElements)
    throw Error("shader " + p.name + ": a texel buffer of " + std::to_string(range / texel) +
                " texels, the device allows 1 to " + std::to_string(lim.maxTexelBufferElements));
  const ViewKey key{b.slice.buffer, b.slice.offset, range, b.texels};
  if (auto it = views_.find(key); it != views_.end()) return it->second;
  VkBufferViewCreateInfo ci{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
  ci.buffer = b.slice.buffer;
  ci.format = b.texels;
  ci.offset = b.slice.offset;
  ci.range = range;
  VkBufferView v;
  HVK_CHECK(vkCreateBufferView(ctx_.device(), &ci, nullptr, &v));
  views_.emplace(key, v);
  return v;
}

void Recorder::stamp(const char* label) {
  if (!profiling_ || queries_used_ >= query_capacity_) return;
  vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, queries_, queries_used_++);
  if (label) labels_.emplace_back(label);
}

void Recorder::dispatch(const Pipeline& p, std::initializer_list<Binding> bindings,
                        const void* push, uint32_t push_bytes, uint32_t gx, uint32_t gy,
                        uint32_t gz, const char* label) {
  dispatch(p, std::vector<Binding>(bindings), push, push_bytes, gx, gy, gz, label);
}

void Recorder::dispatch(const Pipeline& p, const std::vector<Binding>& bindings, const void* push,
                        uint32_t push_bytes, uint32_t gx, uint32_t gy, uint32_t gz,
                        const char* label) {
  if (!recording_) throw Error("Recorder::dispatch outside begin()/submit()");
  if (bindings.size() != p.bindings)
    throw Error("shader " + p.name + " takes " + std::to_string(p.bindings) + " buffers, " +
                std::to_string(bindings.size()) + " given");
  if (push_bytes != p.push_bytes)
    throw Error("shader " + p.name + " takes " + std::to_string(p.push_bytes) +
                " bytes of push constants, " + std::to_string(push_bytes) + " given");
  const auto& lim = ctx_.limits().maxComputeWorkGroupCount;
  if (gx > lim[0] || gy > lim[1] || gz > lim[2])
    throw Error("shader " + p.name + ": dispatch of " + std::to_string(gx) + "x" +
                std::to_string(gy) + "x" + std::to_string(gz) + " workgroups exceeds the device limit");
  if (gx == 0 || gy == 0 || gz == 0) return;
  for (size_t i = 0; i < bindings.size(); ++i) {
    const Binding& b = bindings[i];
    if (!b.slice) throw Error("shader " + p.name + ": a binding has no buffer");
    if ((p.texel_mask >> i & 1) != (b.texels != VK_FORMAT_UNDEFINED))
      throw Error("shader " + p.name + ": binding " + std::to_string(i) + " is " +
                  ((p.texel_mask >> i & 1) ? "a texel buffer" : "a storage buffer") +
                  ", given as " + (b.texels != VK_FORMAT_UNDEFINED ? "texels" : "a storage buffer"));
    if (b.texels != VK_FORMAT_UNDEFINED && b.write)
      throw Error("shader " + p.name + ": texel buffers are read-only");
    if (b.texels == VK_FORMAT_UNDEFINED && b.slice.size > ctx_.limits().maxStorageBufferRange)
      throw Error("shader " + p.name + ": binding " + std::to_string(i) + " of " + std::to_string(b.slice.size) +
                  " bytes; the device's maxStorageBufferRange is " +
                  std::to_string(ctx_.limits().maxStorageBufferRange));
  }
  access(bindings);
  if (shaders_run_.insert(p.name).second) coverage_note::shader(p.name);

  VkDescriptorSet set = allocate_set(p);
  std::vector<VkDescriptorBufferInfo> infos(bindings.size());
  std::vector<VkBufferView> views(bindings.size());
  std::vector<VkWriteDescriptorSet> writes(bindings.size());
  for (size_t i = 0; i < bindings.size(); ++i) {
    writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    writes[i].dstSet = set;
    writes[i].dstBinding = static_cast<uint32_t>(i);
    writes[i].descriptorCount = 1;
    if (bindings[i].texels != VK_FORMAT_UNDEFINED) {
      views[i] = texel_view(p, bindings[i]);
      writes[i].descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
      writes[i].pTexelBufferView = &views[i];
    } else {
      infos[i] = {bindings[i].slice.buffer, bindings[i].slice.offset, bindings[i].slice.size};
      writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
      writes[i].pBufferInfo = &infos[i];
    }
  }
  vkUpdateDescriptorSets(ctx_.device(), static_cast<uint32_t>(writes.size()), writes.data(), 0,
                         nullptr);
  vkCmdBindPipeline(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, p.pipeline);
  vkCmdBindDescriptorSets(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, p.layout, 0, 1, &set, 0, nullptr);
  if (push_bytes) vkCmdPushConstants(cmd_, p.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes, push);
  vkCmdDispatch(cmd_, gx, gy, gz);
  ++dispatches_;
  stamp(label ? label : p.name.c_str());
}

void Recorder::fill(const Slice& s, uint32_t value) {
  if (!recording_) throw Error("Recorder::fill outside begin()/submit()");
  access({out(s)});
  vkCmdFillBuffer(cmd_, s.buffer, s.offset, s.size, value);
}

void Recorder::copy(const Slice& src, const Slice& dst) {
  if (!recording_) throw Error("Recorder::copy outside begin()/submit()");
  if (dst.size < src.size) throw Error("Recorder::copy into a smaller slice");
  access({in(src), out(dst)});
  VkBufferCopy region{src.offset, dst.offset, src.size};
  vkCmdCopyBuffer(cmd_, src.buffer, dst.buffer, 1, &region);
}

void Recorder::submit() {
  if (!recording_) throw Error("Recorder::submit without begin()");
  // Make every write visible to the host before it reads mapped memory or downloads.
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT | VK_ACCESS_TRANSFER_READ_BIT;
  vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                       VK_PIPELINE_STAGE_HOST_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &mb, 0,
                       nullptr, 0, nullptr);
  HVK_CHECK(vkEndCommandBuffer(cmd_));
  recording_ = false;
  ctx_.submit_and_wait(cmd_);
  if (profiling_ && queries_used_ > 1) {
    std::vector<uint64_t> t(queries_used_);
    HVK_CHECK(vkGetQueryPoolResults(ctx_.device(), queries_, 0, queries_used_,
                                    t.size() * sizeof(uint64_t), t.data(), sizeof(uint64_t),
                                    VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
    for (uint32_t i = 1; i < queries_used_ && i - 1 < labels_.size(); ++i)
      timings_.push_back({labels_[i - 1], (t[i] - t[i - 1]) * ctx_.info().timestamp_period_ns * 1e-3});
  }
}

}  // namespace hvk
