#include "engine/memory_choice.h"

#include <algorithm>
#include <cstdio>
#include <tuple>
#include <vector>

namespace hvk {
namespace {

constexpr VkMemoryPropertyFlags kDeviceLocal = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
constexpr VkMemoryPropertyFlags kCached = VK_MEMORY_PROPERTY_HOST_CACHED_BIT;
// Host access needs coherence too: the engine never flushes or invalidates mapped ranges.
constexpr VkMemoryPropertyFlags kHostAccess =
    VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
// Types no buffer of ours belongs in: lazily allocated memory is for transient attachments,
// protected memory needs a protected queue, and AMD's device-coherent/uncached types (0x40,
// 0x80: VK_AMD_device_coherent_memory, which we never enable) are slow debugging memory.
constexpr VkMemoryPropertyFlags kNever =
    VK_MEMORY_PROPERTY_LAZILY_ALLOCATED_BIT | VK_MEMORY_PROPERTY_PROTECTED_BIT | 0x40u | 0x80u;

struct Candidate {
  uint32_t type;
  bool map;
};

bool has(VkMemoryPropertyFlags f, VkMemoryPropertyFlags want) { return (f & want) == want; }

std::vector<uint32_t> usable_types(const VkPhysicalDeviceMemoryProperties& p, uint32_t bits) {
  std::vector<uint32_t> out;
  for (uint32_t i = 0; i < p.memoryTypeCount; ++i)
    if ((bits & (1u << i)) && !(p.memoryTypes[i].propertyFlags & kNever)) out.push_back(i);
  return out;
}

// The device's own memory: the largest device-local heap that holds a usable device-local type.
// (The small device-local heaps are the BAR window of a discrete GPU or a protected carve-out.)
int main_heap(const VkPhysicalDeviceMemoryProperties& p, const std::vector<uint32_t>& types) {
  int best = -1;
  for (uint32_t t : types) {
    if (!(p.memoryTypes[t].propertyFlags & kDeviceLocal)) continue;
    const uint32_t h = p.memoryTypes[t].heapIndex;
    if (best < 0 || p.memoryHeaps[h].size > p.memoryHeaps[best].size) best = static_cast<int>(h);
  }
  return best;
}

// Every type the use may take, best first. The whole policy is here.
std::vector<Candidate> candidates(const VkPhysicalDeviceMemoryProperties& p,
                                  const MemoryRequest& r) {
  const std::vector<uint32_t> types = usable_types(p, r.type_bits);
  auto flags = [&](uint32_t t) { return p.memoryTypes[t].propertyFlags; };
  std::vector<Candidate> out;
  if (r.use == MemoryUse::device) {
    // Only the main heap: device data spilled to system memory over PCIe would be an order of
    // magnitude slower, better an error that says so. Mapped where the main heap itself is
    // host-visible (UMA, integrated and CPU devices, a resizable BAR covering all of VRAM), as
    // transfers then skip the staging copy; host-cached first, for reading results back.
    const int heap = main_heap(p, types);
    if (heap < 0) return out;
    std::vector<uint32_t> in_heap;
    for (uint32_t t : types)
      if (p.memoryTypes[t].heapIndex == uint32_t(heap) && (flags(t) & kDeviceLocal))
        in_heap.push_back(t);
    if (!r.forbid_device_mapping) {
      std::vector<uint32_t> mapped;
      for (uint32_t t : in_heap)
        if (has(flags(t), kHostAccess)) mapped.push_back(t);
      std::stable_sort(mapped.begin(), mapped.end(), [&](uint32_t a, uint32_t b) {
        return (flags(a) & kCached) > (flags(b) & kCached);
      });
      for (uint32_t t : mapped) out.push_back({t, true});
    }
    // Unmapped: the plain device-local type first, so a host-visible one is not used for nothing.
    std::stable_sort(in_heap.begin(), in_heap.end(), [&](uint32_t a, uint32_t b) {
      return (flags(a) & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT) <
             (flags(b) & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT);
    });
    for (uint32_t t : in_heap) out.push_back({t, false});
    return out;
  }
  // Staging: host-visible and coherent. Outside device-local heaps where the device has system
  // memory of its own (the BAR heap is small and shared with the driver); uploads prefer
  // uncached, write-combined memory (the host only writes it, sequentially), readbacks
  // host-cached memory (the host reads it; uncached reads are many times slower).
  std::vector<uint32_t> host;
  for (uint32_t t : types)
    if (has(flags(t), kHostAccess)) host.push_back(t);
  const bool upload = r.use == MemoryUse::upload;
  auto key = [&](uint32_t t) {
    const bool local = flags(t) & kDeviceLocal, cached = flags(t) & kCached;
    return upload ? std::make_tuple(local, cached) : std::make_tuple(!cached, local);
  };
  std::stable_sort(host.begin(), host.end(),
                   [&](uint32_t a, uint32_t b) { return key(a) < key(b); });
  for (uint32_t t : host) out.push_back({t, true});
  return out;
}

std::string mib(VkDeviceSize bytes) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.1f MiB", double(bytes) / double(1 << 20));
  return buf;
}

}  // namespace

const char* memory_use_name(MemoryUse use) {
  switch (use) {
    case MemoryUse::device: return "device";
    case MemoryUse::upload: return "upload staging";
    case MemoryUse::readback: return "readback staging";
  }
  return "?";
}

MemoryChoice choose_memory(const VkPhysicalDeviceMemoryProperties& props,
                           std::span<const VkDeviceSize> available, const MemoryRequest& request) {
  MemoryChoice c;
  c.needed = request.bytes;
  const std::vector<Candidate> list = candidates(props, request);
  if (list.empty()) {
    char bits[16];
    std::snprintf(bits, sizeof bits, "0x%x", request.type_bits);
    c.why = std::string("no memory type suits ") + memory_use_name(request.use) +
            " memory among the buffer's types " + bits;
    return c;
  }
  auto capacity = [&](uint32_t heap, bool* from_budget) {
    const VkDeviceSize size = props.memoryHeaps[heap].size;
    *from_budget = heap < available.size();
    return *from_budget ? std::min(size, available[heap]) : size;
  };
  // The best candidate whose heap has room; a later one is only taken for room, never for speed.
  for (const Candidate& k : list) {
    const uint32_t heap = props.memoryTypes[k.type].heapIndex;
    bool budget = false;
    const VkDeviceSize room = capacity(heap, &budget);
    if (request.bytes <= room) {
      c.fits = true;
      c.type = k.type;
      c.heap = heap;
      c.map = k.map;
      c.available = room;
      c.from_budget = budget;
      return c;
    }
  }
  const Candidate& best = list.front();
  c.type = best.type;
  c.heap = props.memoryTypes[best.type].heapIndex;
  c.map = best.map;
  c.available = capacity(c.heap, &c.from_budget);
  const VkMemoryHeap& h = props.memoryHeaps[c.heap];
  c.why = std::string(memory_use_name(request.use)) + " memory needs " +
          std::to_string(request.bytes) + " bytes (" + mib(request.bytes) + ") in heap " +
          std::to_string(c.heap) + " (" +
          ((h.flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) ? "device-local, " : "system, ") +
          mib(h.size) + "), which " +
          (c.from_budget ? "has " + std::to_string(c.available) + " bytes (" + mib(c.available) +
                               ") left in its budget"
                         : "holds " + std::to_string(c.available) + " bytes");
  return c;
}

}  // namespace hvk
