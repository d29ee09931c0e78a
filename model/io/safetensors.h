#pragma once
// safetensors: 8-byte little-endian header length, JSON header, raw little-endian data.
#include "model/io/array.h"

#include <map>
#include <string>

namespace haptic {

struct Safetensors {
  ArrayMap tensors;
  std::map<std::string, std::string> metadata;  // "__metadata__"
};

Safetensors read_safetensors(const std::string& path);
// The header alone, checked as read_safetensors checks it (so a file cut short is found: its
// offsets pass its size), each tensor's bytes left empty: milliseconds for a multi-GB file.
Safetensors read_safetensors_header(const std::string& path);
// The same from memory; `where` names the source in messages.
Safetensors read_safetensors_bytes(const void* data, size_t size, const std::string& where);
// Atomic (temporary name, then rename).
void write_safetensors(const std::string& path, const ArrayMap& tensors,
                       const std::map<std::string, std::string>& metadata);
// The same from borrowed arrays, so a multi-GB weight set is not copied to be written.
void write_safetensors(const std::string& path, const std::map<std::string, const Array*>& tensors,
                       const std::map<std::string, std::string>& metadata);

}  // namespace haptic
