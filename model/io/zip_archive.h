#pragma once
// The little of libzip that npz and checkpoint reading need, with errors as InputError naming
// the file and the member.
#include "model/io/huge_pages.h"

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

struct zip;

namespace haptic {

class ZipReader {
 public:
  explicit ZipReader(const std::string& path);
  ~ZipReader();
  ZipReader(const ZipReader&) = delete;
  ZipReader& operator=(const ZipReader&) = delete;

  int64_t size() const { return count_; }
  std::string name(int64_t index) const;
  int64_t find(const std::string& name) const;  // -1 when absent
  uint64_t member_size(int64_t index) const;     // uncompressed
  // The whole uncompressed member; a short or failing read is an error.
  ByteBuffer read(int64_t index) const;
  const std::string& path() const { return path_; }

 private:
  zip* za_ = nullptr;
  int64_t count_ = 0;
  uint64_t file_size_ = 0;
  std::string path_;
};

// Writes a zip with the members in the given order, deflated or stored.
void write_zip(const std::string& path,
               const std::vector<std::pair<std::string, std::vector<uint8_t>>>& members,
               bool compress);

}  // namespace haptic
