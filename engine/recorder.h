#pragma once
// Records many dispatches into one command buffer. The recorder, not the caller, is
// responsible for hazards: it remembers the buffer ranges read and written since the last
// barrier and inserts one only when a dispatch touches a range an earlier, unsynchronised one
// wrote (read-after-write, write-after-write) or reads (write-after-read).
#include "engine/memory.h"
#include "engine/pipeline.h"

#include <cstdint>
#include <initializer_list>
#include <map>
#include <set>
#include <tuple>
#include <string>
#include <vector>

namespace hvk {

struct Binding {
  Slice slice;
  bool write = false;
  // A uniform texel buffer of this format (the pipeline's texel_mask says which bindings are);
  // VK_FORMAT_UNDEFINED: a storage buffer.
  VkFormat texels = VK_FORMAT_UNDEFINED;
};
inline Binding in(const Slice& s) { return {s, false}; }
inline Binding out(const Slice& s) { return {s, true}; }
// Read as texels of `format` (R32G32B32A32_SFLOAT: one vec4 per 16 bytes; R16G16B16A16_SFLOAT,
// R32_SFLOAT, R16_SFLOAT, formats every Vulkan device reads as texel buffers); the slice's offset
// must be a multiple of minTexelBufferOffsetAlignment.
inline Binding in_texels(const Slice& s, VkFormat format) { return {s, false, format}; }

struct DispatchTiming {
  std::string label;
  double us = 0;
};

class Recorder {
 public:
  explicit Recorder(const Context& ctx);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Per-dispatch GPU timestamps (when the device has them); read them after submit().
  void set_profiling(bool on) { profiling_ = on && ctx_.info().timestamps; }

  void begin();
  void dispatch(const Pipeline& p, std::initializer_list<Binding> bindings, const void* push,
                uint32_t push_bytes, uint32_t gx, uint32_t gy = 1, uint32_t gz = 1,
                const char* label = nullptr);
  void dispatch(const Pipeline& p, const std::vector<Binding>& bindings, const void* push,
                uint32_t push_bytes, uint32_t gx, uint32_t gy = 1, uint32_t gz = 1,
                const char* label = nullptr);
  void fill(const Slice& s, uint32_t value);
  void copy(const Slice& src, const Slice& dst);
  // Ends recording, submits, waits; afterwards the host may read mapped memory.
  void submit();
  // Drops a recording that failed half-way (an allocation, a refused binding): nothing is
  // submitted, and the next begin() starts afresh.
  void abandon() { recording_ = false; }

  uint32_t dispatch_count() const { return dispatches_; }
  uint32_t barrier_count() const { return barriers_; }
  const std::vector<DispatchTiming>& timings() const { return timings_; }
  // The shaders (Pipeline::name) dispatched since the last clear_shaders_run(), across
  // recordings: what an op actually ran after its per-device and per-call fallbacks, for the
  // kernel self-check's report and the tests that ask for one variant.
  const std::set<std::string>& shaders_run() const { return shaders_run_; }
  void clear_shaders_run() { shaders_run_.clear(); }

 private:
  struct Range {
    VkBuffer buffer;
    VkDeviceSize begin, end;
  };
  void access(const std::vector<Binding>& reads_writes);
  void barrier();
  VkDescriptorSet allocate_set(const Pipeline& p);
  VkBufferView texel_view(const Pipeline& p, const Binding& b);
  void destroy_views();
  void stamp(const char* label);

  const Context& ctx_;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  std::vector<VkDescriptorPool> set_pools_;
  // Views made this recording, one per (buffer, offset, range, format): a weight or an
  // activation bound by many dispatches gets one. Freed at the next begin(), after the wait.
  struct ViewKey {
    VkBuffer buffer;
    VkDeviceSize offset, range;
    VkFormat format;
    bool operator<(const ViewKey& o) const {
      return std::tie(buffer, offset, range, format) < std::tie(o.buffer, o.offset, o.range, o.format);
    }
  };
  std::map<ViewKey, VkBufferView> views_;
  size_t set_pool_ = 0;
  uint32_t sets_in_pool_ = 0;
  std::vector<Range> pending_reads_, pending_writes_;
  bool recording_ = false;
  uint32_t dispatches_ = 0, barriers_ = 0;

  bool profiling_ = false;
  VkQueryPool queries_ = VK_NULL_HANDLE;
  uint32_t query_capacity_ = 0, queries_used_ = 0;
  std::vector<std::string> labels_;
  std::vector<DispatchTiming> timings_;
  std::set<std::string> shaders_run_;
};

}  // namespace hvk
