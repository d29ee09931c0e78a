#include "model/io/sha256.h"

#include "model/io/array.h"

#include <openssl/evp.h>

#include <cstdio>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <vector>

namespace haptic {

namespace {

struct MdCtxFree {
  void operator()(EVP_MD_CTX* c) const { EVP_MD_CTX_free(c); }
};
using MdCtx = std::unique_ptr<EVP_MD_CTX, MdCtxFree>;

MdCtx sha256_begin() {
  MdCtx c(EVP_MD_CTX_new());
  if (!c || EVP_DigestInit_ex(c.get(), EVP_sha256(), nullptr) != 1)
    throw std::runtime_error("OpenSSL: cannot start a SHA-256 digest");
  return c;
}

void sha256_update(EVP_MD_CTX* c, const void* data, size_t size) {
  if (EVP_DigestUpdate(c, data, size) != 1) throw std::runtime_error("OpenSSL: SHA-256 update failed");
}

std::string sha256_finish(EVP_MD_CTX* c) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned len = 0;
  if (EVP_DigestFinal_ex(c, md, &len) != 1 || len != 32)
    throw std::runtime_error("OpenSSL: SHA-256 final failed");
  std::string hex(64, '0');
  static const char* digits = "0123456789abcdef";
  for (unsigned i = 0; i < 32; ++i) {
    hex[2 * i] = digits[md[i] >> 4];
    hex[2 * i + 1] = digits[md[i] & 15];
  }
  return hex;
}

}  // namespace

std::string sha256_hex(const void* data, size_t size) {
  MdCtx c = sha256_begin();
  sha256_update(c.get(), data, size);
  return sha256_finish(c.get());
}

std::string sha256_file_hex(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": cannot open the file to hash it");
  MdCtx c = sha256_begin();
  std::vector<char> buf(1 << 20);
  while (f) {
    f.read(buf.data(), std::streamsize(buf.size()));
    sha256_update(c.get(), buf.data(), size_t(f.gcount()));
  }
  if (f.bad()) throw InputError(path + ": read error while hashing the file");
  return sha256_finish(c.get());
}

}  // namespace haptic
