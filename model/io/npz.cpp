#include "model/io/npz.h"

#include "model/io/atomic_file.h"
#include "model/io/zip_archive.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <optional>

namespace haptic {

namespace {

struct Descr {
  DType dtype;
  bool big_endian;
};

// numpy's dtype.str for the dtypes we hold; anything else (complex, object, strings, ...) has no
// Array counterpart and is refused.
std::optional<Descr> parse_descr(const std::string& d) {
  if (d.size() < 3) return std::nullopt;
  char order = d[0];
  std::string kind = d.substr(1);
  bool big = order == '>';
  if (order != '<' && order != '>' && order != '|' && order != '=') return std::nullopt;
  static const std::pair<const char*, DType> table[] = {
      {"f4", DType::F32}, {"f8", DType::F64}, {"f2", DType::F16}, {"i8", DType::I64},
      {"i4", DType::I32}, {"i2", DType::I16}, {"i1", DType::I8},  {"u1", DType::U8},
      {"b1", DType::Bool}, {"u4", DType::U32}};
  for (auto& [k, t] : table)
    if (kind == k) return Descr{t, big && dtype_size(t) > 1};
  return std::nullopt;
}

const char* descr_of(DType t) {
  switch (t) {
    case DType::F32: return "<f4";
    case DType::F64: return "<f8";
    case DType::F16: return "<f2";
    case DType::I64: return "<i8";
    case DType::I32: return "<i4";
    case DType::I16: return "<i2";
    case DType::I8: return "|i1";
    case DType::U8: return "|u1";
    case DType::Bool: return "|b1";
    case DType::U32: return "<u4";
    case DType::BF16: break;
  }
  return nullptr;
}

// The npy header is a Python dict literal written by numpy: string keys, and values that are
// strings, True/False or tuples of integers. This parser accepts exactly that.
class HeaderParser {
 public:
  HeaderParser(std::string s, std::string where) : s_(std::move(s)), where_(std::move(where)) {}

  void parse(std::string& descr, bool& fortran, std::vector<int64_t>& shape) {
    bool have_descr = false, have_fortran = false, have_shape = false;
    expect('{');
    while (true) {
      skip_ws();
      if (peek() == '}') { ++pos_; break; }
      std::string key = string_lit();
      expect(':');
      skip_ws();
      if (key == "descr") {
        descr = string_lit();
        have_descr = true;
      } else if (key == "fortran_order") {
        fortran = boolean();
        have_fortran = true;
      } else if (key == "shape") {
        shape = tuple();
        have_shape = true;
      } else {
        fail("unexpected key '" + key + "'");
      }
      skip_ws();
      if (peek() == ',') { ++pos_; continue; }
      expect('}');
      break;
    }
    if (!have_descr || !have_fortran || !have_shape)
      fail("header lacks one of 'descr', 'fortran_order', 'shape'");
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(where_ + ": bad .npy header (" + what + ") in \"" + s_ + "\"");
  }
  char peek() const { return pos_ < s_.size() ? s_[pos_] : '\0'; }
  void skip_ws() { while (pos_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[pos_]))) ++pos_; }
  void expect(char c) {
    skip_ws();
    if (peek() != c) fail(std::string("expected '") + c + "' at offset " + std::to_string(pos_));
    ++pos_;
  }
  std::string string_lit() {
    skip_ws();
    char q = peek();
    if (q != '\'' && q != '"') fail("expected a quoted string at offset " + std::to_string(pos_));
    size_t end = s_.find(q, pos_ + 1);
    if (end == std::string::npos) fail("unterminated string");
    std::string out = s_.substr(pos_ + 1, end - pos_ - 1);
    pos_ = end + 1;
    return out;
  }
  bool boolean() {
    if (s_.compare(pos_, 4, "True") == 0) { pos_ += 4; return true; }
    if (s_.compare(pos_, 5, "False") == 0) { pos_ += 5; return false; }
    fail("fortran_order must be True or False");
  }
  std::vector<int64_t> tuple() {
    std::vector<int64_t> out;
    expect('(');
    while (true) {
      skip_ws();
      if (peek() == ')') { ++pos_; break; }
      size_t start = pos_;
      while (pos_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[pos_]))) ++pos_;
      if (start == pos_ || pos_ - start > 15) fail("shape entries must be non-negative integers");
      out.push_back(std::stoll(s_.substr(start, pos_ - start)));
      skip_ws();
      if (peek() == 'L') ++pos_;  // Python 2 long literal
      skip_ws();
      if (peek() == ',') { ++pos_; continue; }
      expect(')');
      break;
    }
    return out;
  }

  std::string s_, where_;
  size_t pos_ = 0;
};

// Fortran order to C order: element at Fortran linear index f has multi-index with the first
// axis fastest; we write it at that multi-index's C linear position.
ByteBuffer fortran_to_c(const uint8_t* src, const std::vector<int64_t>& shape, size_t esz) {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  ByteBuffer out(static_cast<size_t>(n) * esz);
  const size_t nd = shape.size();
  std::vector<int64_t> cstride(nd, 1);
  for (size_t i = nd; i-- > 1;) cstride[i - 1] = cstride[i] * shape[i];
  std::vector<int64_t> idx(nd, 0);
  for (int64_t f = 0; f < n; ++f) {
    int64_t c = 0;
    for (size_t i = 0; i < nd; ++i) c += idx[i] * cstride[i];
    std::memcpy(out.data() + c * esz, src + f * esz, esz);
    for (size_t i = 0; i < nd; ++i) {
      if (++idx[i] < shape[i]) break;
      idx[i] = 0;
    }
  }
  return out;
}

}  // namespace

namespace {

struct NpyHeader {
  std::string descr;
  bool fortran = false;
  std::vector<int64_t> shape;
  size_t data_offset = 0;
};

NpyHeader parse_npy_header(const uint8_t* p, size_t size, const std::string& where) {
  static const uint8_t magic[6] = {0x93, 'N', 'U', 'M', 'P', 'Y'};
  if (size < 10 || std::memcmp(p, magic, 6) != 0)
    throw InputError(where + ": not a .npy array (bad magic or shorter than 10 bytes)");
  const uint8_t major = p[6];
  size_t header_len, header_start;
  if (major == 1) {
    header_len = p[8] | (p[9] << 8);
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (size < 12) throw InputError(where + ": truncated .npy header");
    header_len = p[8] | (p[9] << 8) | (static_cast<size_t>(p[10]) << 16) |
                 (static_cast<size_t>(p[11]) << 24);
    header_start = 12;
  } else {
    throw InputError(where + ": unsupported .npy format version " + std::to_string(major) +
                     " (expected 1, 2 or 3)");
  }
  if (header_len > size - header_start)
    throw InputError(where + ": truncated .npy header (needs " + std::to_string(header_len) +
                     " bytes, " + std::to_string(size - header_start) + " present)");
  NpyHeader h;
  std::string text(reinterpret_cast<const char*>(p + header_start), header_len);
  HeaderParser(text, where).parse(h.descr, h.fortran, h.shape);
  h.data_offset = header_start + header_len;
  return h;
}

// numpy's fixed-width text dtypes: 'U' (UTF-32 code points) and 'S' (bytes).
bool is_text(const std::string& descr) {
  return descr.size() >= 2 && (descr[1] == 'U' || descr[1] == 'S');
}

void append_utf8(std::string& out, uint32_t c) {
  if (c < 0x80) {
    out += static_cast<char>(c);
  } else if (c < 0x800) {
    out += static_cast<char>(0xc0 | (c >> 6));
    out += static_cast<char>(0x80 | (c & 0x3f));
  } else if (c < 0x10000) {
    out += static_cast<char>(0xe0 | (c >> 12));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3f));
    out += static_cast<char>(0x80 | (c & 0x3f));
  } else {
    out += static_cast<char>(0xf0 | (c >> 18));
    out += static_cast<char>(0x80 | ((c >> 12) & 0x3f));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3f));
    out += static_cast<char>(0x80 | (c & 0x3f));
  }
}

std::vector<uint32_t> utf8_to_utf32(const std::string& s, const std::string& where) {
  std::vector<uint32_t> out;
  for (size_t i = 0; i < s.size();) {
    auto b = static_cast<uint8_t>(s[i]);
    int len = b < 0x80 ? 1 : (b >> 5) == 6 ? 2 : (b >> 4) == 14 ? 3 : (b >> 3) == 30 ? 4 : 0;
    if (len == 0 || i + len > s.size())
      throw std::invalid_argument(where + ": string is not valid UTF-8");
    uint32_t c = len == 1 ? b : b & (0x7f >> len);
    for (int k = 1; k < len; ++k) c = (c << 6) | (static_cast<uint8_t>(s[i + k]) & 0x3f);
    out.push_back(c);
    i += len;
  }
  return out;
}

std::vector<uint8_t> npy_with_header(const std::string& descr, const std::string& shape,
                                     const uint8_t* data, size_t size) {
  std::string header = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': " + shape +
                       ", }";
  // numpy pads so that the data starts at a multiple of 64 and ends the header with '\n'.
  size_t total = 10 + header.size() + 1;
  bool v2 = false;
  size_t padded = (total + 63) / 64 * 64;
  if (padded - 10 > 0xffff) {
    v2 = true;
    total = 12 + header.size() + 1;
    padded = (total + 63) / 64 * 64;
  }
  header.append(padded - total, ' ');
  header += '\n';
  const size_t hl = header.size();
  std::string prefix = "\x93NUMPY";
  prefix += static_cast<char>(v2 ? 2 : 1);
  prefix += '\0';
  for (int i = 0; i < (v2 ? 4 : 2); ++i) prefix += static_cast<char>((hl >> (8 * i)) & 0xff);
  prefix += header;
  std::vector<uint8_t> out(prefix.size() + size);
  std::memcpy(out.data(), prefix.data(), prefix.size());
  if (size) std::memcpy(out.data() + prefix.size(), data, size);
  return out;
}

}  // namespace

Array read_npy_bytes(const void* data, size_t size, const std::string& where) {
  const auto* p = static_cast<const uint8_t*>(data);
  NpyHeader h = parse_npy_header(p, size, where);
  auto d = parse_descr(h.descr);
  if (!d)
    throw InputError(where + ": unsupported dtype '" + h.descr +
                     "' (expected one of float32/64/16, int64/32/16/8, uint8/32, bool)");
  Array a;
  a.dtype = d->dtype;
  a.shape = h.shape;
  const size_t esz = dtype_size(a.dtype);
  const size_t need = static_cast<size_t>(checked_numel(a.shape, where)) * esz;
  const size_t have = size - h.data_offset;
  if (have != need)
    throw InputError(where + ": data of shape " + a.shape_str() + " and dtype " +
                     dtype_name(a.dtype) + " needs " + std::to_string(need) + " bytes, " +
                     std::to_string(have) + " present" + (have < need ? " (truncated)" : ""));
  const uint8_t* body = p + h.data_offset;
  if (h.fortran && a.shape.size() > 1) {
    a.bytes = fortran_to_c(body, a.shape, esz);
  } else {
    a.bytes.assign(body, body + need);
  }
  if (d->big_endian)
    for (size_t i = 0; i < a.bytes.size(); i += esz) std::reverse(&a.bytes[i], &a.bytes[i] + esz);
  return a;
}

std::vector<uint8_t> write_npy_bytes(const Array& a) {
  const char* descr = descr_of(a.dtype);
  if (!descr)
    throw std::invalid_argument(std::string("write_npy_bytes: numpy has no dtype ") +
                                dtype_name(a.dtype));
  if (a.bytes.size() != static_cast<size_t>(a.numel()) * dtype_size(a.dtype))
    throw std::invalid_argument("write_npy_bytes: array of shape " + a.shape_str() + " holds " +
                                std::to_string(a.bytes.size()) + " bytes");
  std::string shape = "(";
  for (size_t i = 0; i < a.shape.size(); ++i) shape += std::to_string(a.shape[i]) + ", ";
  if (a.shape.size() > 1) shape.resize(shape.size() - 2);
  else if (a.shape.size() == 1) shape.resize(shape.size() - 1);
  shape += ")";
  return npy_with_header(descr, shape, a.bytes.data(), a.bytes.size());
}

ArrayMap read_npz(const std::string& path) {
  ZipReader zip(path);
  ArrayMap out;
  for (int64_t i = 0; i < zip.size(); ++i) {
    std::string name = zip.name(i);
    if (name.size() < 4 || name.compare(name.size() - 4, 4, ".npy") != 0) continue;
    const ByteBuffer bytes = zip.read(i);
    const std::string where = path + ": member '" + name + "'";
    if (is_text(parse_npy_header(bytes.data(), bytes.size(), where).descr)) continue;
    out[name.substr(0, name.size() - 4)] = read_npy_bytes(bytes.data(), bytes.size(), where);
  }
  return out;
}

std::map<std::string, std::string> read_npz_strings(const std::string& path) {
  ZipReader zip(path);
  std::map<std::string, std::string> out;
  for (int64_t i = 0; i < zip.size(); ++i) {
    std::string name = zip.name(i);
    if (name.size() < 4 || name.compare(name.size() - 4, 4, ".npy") != 0) continue;
    const ByteBuffer bytes = zip.read(i);
    const std::string where = path + ": member '" + name + "'";
    NpyHeader h = parse_npy_header(bytes.data(), bytes.size(), where);
    if (!is_text(h.descr) || checked_numel(h.shape, where) != 1) continue;
    const bool wide = h.descr[1] == 'U', big = h.descr[0] == '>';
    const std::string digits = h.descr.substr(2);
    if (digits.empty() || digits.size() > 9 ||
        digits.find_first_not_of("0123456789") != std::string::npos)
      throw InputError(where + ": bad text dtype '" + h.descr + "'");
    const size_t chars = std::stoul(digits), esz = wide ? 4 : 1;
    if (bytes.size() - h.data_offset != chars * esz)
      throw InputError(where + ": text of dtype '" + h.descr + "' needs " +
                       std::to_string(chars * esz) + " bytes, " +
                       std::to_string(bytes.size() - h.data_offset) + " present");
    const uint8_t* q = bytes.data() + h.data_offset;
    std::string s;
    for (size_t k = 0; k < chars; ++k) {
      uint32_t c = 0;
      if (wide)
        for (int b = 0; b < 4; ++b) c |= static_cast<uint32_t>(q[4 * k + (big ? 3 - b : b)]) << (8 * b);
      else
        c = q[k];
      if (c == 0) break;  // numpy pads with NULs
      if (wide) append_utf8(s, c);
      else s += static_cast<char>(c);
    }
    out[name.substr(0, name.size() - 4)] = s;
  }
  return out;
}

void write_npz(const std::string& path, const ArrayMap& arrays, bool compress,
               const std::map<std::string, std::string>& strings) {
  std::vector<std::pair<std::string, std::vector<uint8_t>>> members;
  members.reserve(arrays.size() + strings.size());
  for (const auto& [key, a] : arrays) members.emplace_back(key + ".npy", write_npy_bytes(a));
  for (const auto& [key, text] : strings) {
    if (arrays.count(key))
      throw std::invalid_argument("write_npz: '" + key + "' is both an array and a string");
    std::vector<uint32_t> cp = utf8_to_utf32(text, "write_npz: string '" + key + "'");
    if (cp.empty()) cp.push_back(0);  // numpy's '' is '<U1'
    std::vector<uint8_t> le(cp.size() * 4);
    for (size_t k = 0; k < cp.size(); ++k)
      for (int b = 0; b < 4; ++b) le[4 * k + b] = static_cast<uint8_t>(cp[k] >> (8 * b));
    members.emplace_back(key + ".npy", npy_with_header("<U" + std::to_string(cp.size()), "()",
                                                       le.data(), le.size()));
  }
  write_file_atomic(path, [&](const std::string& tmp) { write_zip(tmp, members, compress); });
}

const Array& require(const ArrayMap& m, const std::string& key, const std::string& where) {
  auto it = m.find(key);
  if (it == m.end()) throw InputError(where + ": missing array '" + key + "'");
  return it->second;
}

const Array& require(const ArrayMap& m, const std::string& key, const std::vector<int64_t>& shape,
                     const std::string& where) {
  const Array& a = require(m, key, where);
  bool ok = a.shape.size() == shape.size();
  for (size_t i = 0; ok && i < shape.size(); ++i) ok = shape[i] < 0 || shape[i] == a.shape[i];
  if (!ok) {
    Array want;
    want.shape = shape;
    throw InputError(where + ": array '" + key + "' has shape " + a.shape_str() +
                     ", expected " + want.shape_str() + " (-1 = any)");
  }
  return a;
}

const Array& require(const ArrayMap& m, const std::string& key, DType dtype,
                     const std::vector<int64_t>& shape, const std::string& where) {
  const Array& a = require(m, key, shape, where);
  if (a.dtype != dtype)
    throw InputError(where + ": array '" + key + "' has dtype " + dtype_name(a.dtype) +
                     ", expected " + dtype_name(dtype));
  return a;
}

}  // namespace haptic
