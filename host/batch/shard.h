#pragma once
// `--shard I/N`: shard I (0-based, 0 <= I < N) takes the manifest entries whose 0-based index
// modulo N is I. By index rather than by a hash of the name, so the shards differ in size by at
// most one video, and appending videos to the manifest leaves every earlier video in its shard.
// The N shards together take every entry exactly once.
#include "host/batch/manifest.h"

#include <string>
#include <vector>

namespace haptic {

struct Shard {
  int index = 0, count = 1;
  bool whole() const { return count == 1; }
  // "" for the whole manifest, else ".shard-I-of-N" (the report files' infix).
  std::string tag() const;
};

// "I/N"; InputError naming --shard and what was expected.
Shard parse_shard(const std::string& s);

std::vector<ManifestEntry> select_shard(const std::vector<ManifestEntry>& all, const Shard& shard);

}  // namespace haptic
