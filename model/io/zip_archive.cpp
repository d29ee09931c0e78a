#include "model/io/zip_archive.h"

#include "model/io/array.h"

#include <zip.h>

#include <ctime>
#include <filesystem>
#include <memory>

namespace haptic {

namespace {

std::string zip_error_text(int code) {
  zip_error_t e;
  zip_error_init_with_code(&e, code);
  std::string s = zip_error_strerror(&e);
  zip_error_fini(&e);
  return s;
}

}  // namespace

ZipReader::ZipReader(const std::string& path) : path_(path) {
  int err = 0;
  za_ = zip_open(path.c_str(), ZIP_RDONLY, &err);
  if (!za_) {
    std::string why = zip_error_text(err);
    if (err == ZIP_ER_NOENT) throw InputError(path + ": file not found");
    throw InputError(path + ": not a readable zip archive (" + why +
                     "); the file may be truncated or of another format");
  }
  count_ = zip_get_num_entries(za_, 0);
  std::error_code ec;
  file_size_ = std::filesystem::file_size(path, ec);
  if (ec) file_size_ = UINT64_MAX;  // unknown: the size check below then only bounds deflate
}

ZipReader::~ZipReader() {
  if (za_) zip_discard(za_);
}

std::string ZipReader::name(int64_t index) const {
  const char* n = zip_get_name(za_, static_cast<zip_uint64_t>(index), ZIP_FL_ENC_GUESS);
  if (!n) throw InputError(path_ + ": cannot read the name of zip entry " + std::to_string(index));
  return n;
}

int64_t ZipReader::find(const std::string& name) const {
  return zip_name_locate(za_, name.c_str(), ZIP_FL_ENC_GUESS);
}

uint64_t ZipReader::member_size(int64_t index) const {
  zip_stat_t st;
  zip_stat_init(&st);
  if (zip_stat_index(za_, static_cast<zip_uint64_t>(index), 0, &st) != 0 ||
      !(st.valid & ZIP_STAT_SIZE))
    throw InputError(path_ + ": cannot read the size of zip member '" + name(index) + "'");
  return st.size;
}

ByteBuffer ZipReader::read(int64_t index) const {
  const std::string member = name(index);
  const uint64_t size = member_size(index);
  // The declared size comes from the file: check it against what the stored bytes can yield
  // before allocating it, so a forged directory entry cannot ask for gigabytes.
  zip_stat_t st;
  zip_stat_init(&st);
  if (zip_stat_index(za_, static_cast<zip_uint64_t>(index), 0, &st) == 0 &&
      (st.valid & ZIP_STAT_COMP_SIZE) && (st.valid & ZIP_STAT_COMP_METHOD)) {
    // Deflate expands at most 1032:1; a stored member is its bytes.
    const bool stored = st.comp_method == ZIP_CM_STORE;
    const uint64_t most = stored ? st.comp_size : st.comp_size * 1032 + 1024;
    if (st.comp_size > file_size_ || size > most)
      throw InputError(path_ + ": zip member '" + member + "' declares " + std::to_string(size) +
                       " bytes (" + std::to_string(st.comp_size) + " stored) in a file of " +
                       std::to_string(file_size_) +
                       " bytes; the member is larger than the file (damaged or forged archive)");
  }
  zip_file_t* f = zip_fopen_index(za_, static_cast<zip_uint64_t>(index), 0);
  if (!f)
    throw InputError(path_ + ": cannot open zip member '" + member + "' (" +
                     zip_strerror(za_) + ")");
  std::unique_ptr<zip_file_t, decltype(&zip_fclose)> guard(f, &zip_fclose);
  ByteBuffer out(size);
  uint64_t got = 0;
  while (got < size) {
    zip_int64_t n = zip_fread(f, out.data() + got, size - got);
    if (n < 0)
      throw InputError(path_ + ": zip member '" + member + "' is damaged or truncated (" +
                       zip_file_strerror(f) + ")");
    if (n == 0) break;
    got += static_cast<uint64_t>(n);
  }
  if (got != size)
    throw InputError(path_ + ": zip member '" + member + "' is truncated (" +
                     std::to_string(got) + " of " + std::to_string(size) + " bytes)");
  return out;
}

namespace {
// 2000-01-01 12:00 UTC: a valid DOS date in every time zone (libzip stores local time).
constexpr time_t kMemberTime = 946728000;
}  // namespace

void write_zip(const std::string& path,
               const std::vector<std::pair<std::string, std::vector<uint8_t>>>& members,
               bool compress) {
  int err = 0;
  zip_t* za = zip_open(path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &err);
  if (!za) throw InputError(path + ": cannot create zip (" + zip_error_text(err) + ")");
  auto fail = [&](const std::string& what) {
    std::string msg = path + ": " + what + " (" + zip_strerror(za) + ")";
    zip_discard(za);
    throw InputError(msg);
  };
  for (const auto& [name, bytes] : members) {
    // The buffers outlive zip_close, so libzip may reference them without copying.
    zip_source_t* src = zip_source_buffer(za, bytes.data(), bytes.size(), 0);
    if (!src) fail("cannot add member '" + name + "'");
    zip_int64_t idx = zip_file_add(za, name.c_str(), src, ZIP_FL_ENC_UTF_8 | ZIP_FL_OVERWRITE);
    if (idx < 0) {
      zip_source_free(src);
      fail("cannot add member '" + name + "'");
    }
    if (zip_set_file_compression(za, static_cast<zip_uint64_t>(idx),
                                 compress ? ZIP_CM_DEFLATE : ZIP_CM_STORE, 0) != 0)
      fail("cannot set compression of member '" + name + "'");
    // One fixed member time, so the same arrays give the same file byte for byte (checksums,
    // caches, the determinism test); the file's own time on disk stays the real one.
    if (zip_file_set_mtime(za, static_cast<zip_uint64_t>(idx), kMemberTime, 0) != 0)
      fail("cannot set the time of member '" + name + "'");
  }
  if (zip_close(za) != 0) fail("cannot write zip");
}

}  // namespace haptic
