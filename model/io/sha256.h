#pragma once
// SHA-256 of a file or of bytes in memory, as 64 lowercase hex digits (what sha256sum prints),
// through OpenSSL's libcrypto (already in the process through libzip). Used to authenticate
// downloaded files whose published hash we know, e.g. the MediaPipe Hands models.
#include <cstddef>
#include <string>

namespace haptic {

// Throws InputError naming the file when it cannot be opened or read.
std::string sha256_file_hex(const std::string& path);
std::string sha256_hex(const void* data, size_t size);

}  // namespace haptic
