#pragma once
// "Did you mean ...?" for a misspelt name: a command, an option, a JSON field. Shared by the
// command line (main.cpp), the boxes file and the batch manifest so every message reads alike.
#include <string>
#include <vector>

namespace haptic {

// The known name closest to `name` by edit distance (insertions, deletions, substitutions and
// swaps of neighbours, case-insensitive), or "" when none is within reach: a distance of at most
// 2, or a third of the name's length for longer names, so "intrinsic" finds "intrinsics" but
// "video" does not become "boxes".
std::string nearest_name(const std::string& name, const std::vector<std::string>& known);

// "unknown field \"intrinsic\" (did you mean \"intrinsics\"? known: tracks, intrinsics)".
std::string unknown_name_message(const std::string& what, const std::string& name,
                                 const std::vector<std::string>& known);

}  // namespace haptic
