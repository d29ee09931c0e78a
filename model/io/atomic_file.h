#pragma once
// Every output file appears whole or not at all: it is written under a temporary name in the
// same folder and renamed when complete; on any exception the temporary is removed.
#include <functional>
#include <string>

namespace haptic {

// Calls write(tmp_path), then renames tmp_path to path.
void write_file_atomic(const std::string& path, const std::function<void(const std::string&)>& write);
// Convenience for in-memory contents.
void write_bytes_atomic(const std::string& path, const void* data, size_t size);

}  // namespace haptic
