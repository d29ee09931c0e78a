#include "host/batch/shard.h"

#include "model/io/array.h"

#include <charconv>

namespace haptic {

std::string Shard::tag() const {
  if (whole()) return {};
  return ".shard-" + std::to_string(index) + "-of-" + std::to_string(count);
}

Shard parse_shard(const std::string& s) {
  const auto bad = [&](const std::string& why) {
    return InputError("--shard '" + s + "': " + why + " (expected I/N with 0 <= I < N, e.g. 0/4)");
  };
  const size_t slash = s.find('/');
  if (slash == std::string::npos) throw bad("no '/'");
  Shard sh;
  const char* b = s.data();
  auto r1 = std::from_chars(b, b + slash, sh.index);
  auto r2 = std::from_chars(b + slash + 1, b + s.size(), sh.count);
  if (slash == 0 || r1.ec != std::errc() || r1.ptr != b + slash || r2.ec != std::errc() ||
      r2.ptr != b + s.size() || slash + 1 == s.size())
    throw bad("not two whole numbers");
  if (sh.count < 1) throw bad("N must be at least 1");
  if (sh.index < 0 || sh.index >= sh.count) throw bad("I must be between 0 and N-1");
  return sh;
}

std::vector<ManifestEntry> select_shard(const std::vector<ManifestEntry>& all, const Shard& shard) {
  std::vector<ManifestEntry> out;
  for (const auto& e : all)
    if (e.index % shard.count == shard.index) out.push_back(e);
  return out;
}

}  // namespace haptic
