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

// Temporaries being written right now, so that a signal handler can remove them before the
// process dies. write_file_atomic registers its own; any other writer of a temporary (the mp4
// writer) registers it for as long as it may exist. A path that does not fit the fixed table
// (over 64 at once, or longer than 4095 bytes) is simply not covered.
void register_temporary(const std::string& path);
void unregister_temporary(const std::string& path);
// Unlinks every registered temporary. Async-signal-safe: no allocation, no locks.
void remove_live_temporaries() noexcept;

}  // namespace haptic
