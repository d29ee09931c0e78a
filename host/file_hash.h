#pragma once
// A content hash of a file for summary.json (which weights produced these numbers): 64-bit
// FNV-1a over the bytes, as 16 hex digits. Not cryptographic; it identifies, it does not
// authenticate.
#include <string>

namespace haptic {

std::string file_hash_fnv1a64(const std::string& path);

}  // namespace haptic
