#include "engine/coverage.h"

#include <cstdio>
#include <cstdlib>
#include <mutex>

namespace hvk {
namespace {
std::mutex g_mu;
Coverage g_cov;

std::string json_list(const std::set<std::string>& s) {
  std::string out = "[";
  for (const auto& x : s) out += (out.size() > 1 ? ", \"" : "\"") + x + "\"";  // names carry no quotes
  return out + "]";
}
}  // namespace

Coverage coverage() {
  std::lock_guard<std::mutex> l(g_mu);
  return g_cov;
}

std::string coverage_json() {
  const Coverage c = coverage();
  char counts[256];
  std::snprintf(counts, sizeof counts,
                "\"direct_uploads\": %llu, \"staged_uploads\": %llu, \"direct_readbacks\": %llu, "
                "\"staged_readbacks\": %llu",
                (unsigned long long)c.direct_uploads, (unsigned long long)c.staged_uploads,
                (unsigned long long)c.direct_readbacks, (unsigned long long)c.staged_readbacks);
  return "{\"shaders\": " + json_list(c.shaders) + ", " + counts + ", \"memory\": " + json_list(c.memory) +
         ", \"queues\": " + json_list(c.queues) + ", \"profiles\": " + json_list(c.profiles) + "}";
}

void append_coverage_log() {
  const char* log = std::getenv("HAPTIC_COVERAGE_LOG");
  if (!log || !*log) return;
  if (FILE* f = std::fopen(log, "a")) {  // one line in one write: programs append side by side
    std::fprintf(f, "%s\n", coverage_json().c_str());
    std::fclose(f);
  }
}

namespace coverage_note {
void shader(const std::string& name) {
  std::lock_guard<std::mutex> l(g_mu);
  g_cov.shaders.insert(name);
}

void transfer(bool upload, bool staged) {
  std::lock_guard<std::mutex> l(g_mu);
  ++(upload ? (staged ? g_cov.staged_uploads : g_cov.direct_uploads)
            : (staged ? g_cov.staged_readbacks : g_cov.direct_readbacks));
}

void memory(const char* use, uint32_t type, uint32_t flags) {
  char b[96];
  std::snprintf(b, sizeof b, "%s: type %u flags 0x%x", use, type, flags);
  std::lock_guard<std::mutex> l(g_mu);
  g_cov.memory.insert(b);
}

void queue(uint32_t family, uint32_t flags) {
  char b[96];
  std::snprintf(b, sizeof b, "family %u (%s%s)", family, (flags & 2u) ? "compute" : "?",
                (flags & 1u) ? "+graphics" : " only");
  std::lock_guard<std::mutex> l(g_mu);
  g_cov.queues.insert(b);
}

void profile(const std::string& p) {
  std::lock_guard<std::mutex> l(g_mu);
  g_cov.profiles.insert(p);
}
}  // namespace coverage_note

}  // namespace hvk
