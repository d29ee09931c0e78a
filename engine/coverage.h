#pragma once
// What this process ran on Vulkan, for the coverage table of the device matrix
// (tools/vk_coverage.sh): the shaders any recorder dispatched, the transfers that went direct
// through mapped memory or through staging, the memory types blocks were allocated in, and the
// queue families and profiles contexts opened. Recording is cheap (a shader is noted the first
// time a recorder dispatches it); reading is for reports, not for decisions.
#include <cstdint>
#include <set>
#include <string>

namespace hvk {

struct Coverage {
  std::set<std::string> shaders;
  uint64_t direct_uploads = 0, staged_uploads = 0, direct_readbacks = 0, staged_readbacks = 0;
  std::set<std::string> memory;  // "device: type 0 flags 0x7", "readback: ..."
  std::set<std::string> queues;  // "family 0 (compute+graphics)"
  std::set<std::string> profiles;
};

Coverage coverage();
// One JSON object of coverage(), on one line.
std::string coverage_json();
// Appends coverage_json() as one line to the file HAPTIC_COVERAGE_LOG names, if it is set (the
// test programs and the haptic program call it at exit).
void append_coverage_log();

namespace coverage_note {
void shader(const std::string& name);
void transfer(bool upload, bool staged);
void memory(const char* use, uint32_t type, uint32_t flags);
void queue(uint32_t family, uint32_t flags);
void profile(const std::string& p);
}  // namespace coverage_note

}  // namespace hvk
