#include "model/io/safetensors.h"

#include "model/io/atomic_file.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

#include <unistd.h>

namespace haptic {

namespace {

// The reference implementation refuses headers above 100 MB; a larger length is a damaged file.
constexpr uint64_t kMaxHeader = 100'000'000;

const std::pair<const char*, DType> kDTypes[] = {
    {"F32", DType::F32}, {"F64", DType::F64}, {"F16", DType::F16}, {"BF16", DType::BF16},
    {"I64", DType::I64}, {"I32", DType::I32}, {"I16", DType::I16}, {"I8", DType::I8},
    {"U8", DType::U8},   {"BOOL", DType::Bool}, {"U32", DType::U32}};

const char* st_name(DType t) {
  for (auto& [n, d] : kDTypes)
    if (d == t) return n;
  return "?";
}

using File = std::unique_ptr<FILE, decltype(&std::fclose)>;

struct Entry {
  std::string name;
  uint64_t begin, end;
};

}  // namespace

namespace {

// Reads from any stream of known size: a file, or memory through fmemopen.
// with_data false: the header alone (names, dtypes, shapes, offsets checked against the file's
// size), every tensor's bytes left empty.
Safetensors read_stream(const File& f, uint64_t fsize, const std::string& path, bool with_data = true) {
  uint8_t len8[8];
  if (fsize < 8 || std::fread(len8, 1, 8, f.get()) != 8)
    throw InputError(path + ": not a safetensors file (shorter than the 8-byte header length)");
  uint64_t hlen = 0;
  for (int i = 7; i >= 0; --i) hlen = (hlen << 8) | len8[i];
  if (hlen > kMaxHeader || hlen > fsize - 8)
    throw InputError(path + ": safetensors header length " + std::to_string(hlen) +
                     " exceeds the file (" + std::to_string(fsize) +
                     " bytes) or the 100 MB limit; the file is truncated or not safetensors");
  std::string header(hlen, '\0');
  if (std::fread(header.data(), 1, hlen, f.get()) != hlen)
    throw InputError(path + ": cannot read the safetensors header");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(header);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path + ": safetensors header is not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object()) throw InputError(path + ": safetensors header is not a JSON object");

  const uint64_t data_start = 8 + hlen, data_size = fsize - data_start;
  Safetensors out;
  std::vector<Entry> entries;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& name = it.key();
    const auto& v = it.value();
    if (name == "__metadata__") {
      if (!v.is_object()) throw InputError(path + ": '__metadata__' must be an object of strings");
      for (auto m = v.begin(); m != v.end(); ++m) {
        if (!m.value().is_string())
          throw InputError(path + ": '__metadata__." + m.key() + "' must be a string");
        out.metadata[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    const std::string where = path + ": tensor '" + name + "'";
    if (!v.is_object() || !v.contains("dtype") || !v.contains("shape") ||
        !v.contains("data_offsets"))
      throw InputError(where + ": entry needs 'dtype', 'shape' and 'data_offsets'");
    const auto& jd = v.at("dtype");
    const auto& js = v.at("shape");
    const auto& jo = v.at("data_offsets");
    if (!jd.is_string()) throw InputError(where + ": 'dtype' must be a string");
    std::string dt = jd.get<std::string>();
    auto d = std::find_if(std::begin(kDTypes), std::end(kDTypes),
                          [&](auto& p) { return dt == p.first; });
    if (d == std::end(kDTypes))
      throw InputError(where + ": unsupported dtype '" + dt +
                       "' (expected F32, F16, BF16, F64, I64, I32, I16, I8, U8, BOOL or U32)");
    Array a;
    a.dtype = d->second;
    if (!js.is_array()) throw InputError(where + ": 'shape' must be a list");
    for (const auto& e : js) {
      if (!e.is_number_unsigned())
        throw InputError(where + ": shape entries must be non-negative integers");
      const uint64_t dim = e.get<uint64_t>();
      if (dim > (uint64_t{1} << 40)) throw InputError(where + ": shape is implausibly large");
      a.shape.push_back(static_cast<int64_t>(dim));
    }
    const uint64_t numel = static_cast<uint64_t>(checked_numel(a.shape, where));
    if (!jo.is_array() || jo.size() != 2 || !jo[0].is_number_unsigned() ||
        !jo[1].is_number_unsigned())
      throw InputError(where + ": 'data_offsets' must be [begin, end]");
    uint64_t b = jo[0].get<uint64_t>(), e = jo[1].get<uint64_t>();
    if (b > e || e > data_size)
      throw InputError(where + ": data_offsets [" + std::to_string(b) + ", " + std::to_string(e) +
                       "] lie outside the " + std::to_string(data_size) +
                       "-byte data section (truncated file?)");
    if (e - b != numel * dtype_size(a.dtype))
      throw InputError(where + ": data_offsets span " + std::to_string(e - b) +
                       " bytes, but shape " + a.shape_str() + " of " + dt + " needs " +
                       std::to_string(numel * dtype_size(a.dtype)));
    entries.push_back({name, b, e});
    out.tensors.emplace(name, std::move(a));
  }
  std::sort(entries.begin(), entries.end(),
            [](const Entry& x, const Entry& y) { return x.begin < y.begin; });
  for (size_t i = 1; i < entries.size(); ++i)
    if (entries[i].begin < entries[i - 1].end)
      throw InputError(path + ": tensors '" + entries[i - 1].name + "' and '" + entries[i].name +
                       "' overlap in the data section");
  if (!with_data) return out;
  // Read in file order straight into each tensor, so a multi-GB file is held once.
  for (const Entry& en : entries) {
    Array& a = out.tensors.at(en.name);
    a.bytes.resize(en.end - en.begin);
    if (a.bytes.empty()) continue;
    if (fseeko(f.get(), static_cast<off_t>(data_start + en.begin), SEEK_SET) != 0 ||
        std::fread(a.bytes.data(), 1, a.bytes.size(), f.get()) != a.bytes.size())
      throw InputError(path + ": tensor '" + en.name + "': cannot read its data (truncated?)");
  }
  return out;
}

}  // namespace

namespace {

Safetensors read_file(const std::string& path, bool with_data) {
  File f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw InputError(path + ": cannot open (" + std::strerror(errno) + ")");
  if (std::fseek(f.get(), 0, SEEK_END) != 0) throw InputError(path + ": cannot seek");
  const long fsize_l = std::ftell(f.get());
  if (fsize_l < 0) throw InputError(path + ": cannot tell the file size");
  std::rewind(f.get());
  return read_stream(f, static_cast<uint64_t>(fsize_l), path, with_data);
}

}  // namespace

Safetensors read_safetensors(const std::string& path) { return read_file(path, true); }

Safetensors read_safetensors_header(const std::string& path) { return read_file(path, false); }

Safetensors read_safetensors_bytes(const void* data, size_t size, const std::string& where) {
  if (size < 8)
    throw InputError(where + ": not a safetensors file (shorter than the 8-byte header length)");
  File f(fmemopen(const_cast<void*>(data), size, "rb"), &std::fclose);
  if (!f) throw InputError(where + ": cannot read from memory (" + std::strerror(errno) + ")");
  return read_stream(f, size, where);
}

void write_safetensors(const std::string& path, const ArrayMap& tensors,
                       const std::map<std::string, std::string>& metadata) {
  std::map<std::string, const Array*> refs;
  for (const auto& [k, a] : tensors) refs.emplace(k, &a);
  write_safetensors(path, refs, metadata);
}

void write_safetensors(const std::string& path, const std::map<std::string, const Array*>& tensors,
                       const std::map<std::string, std::string>& metadata) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  if (!metadata.empty()) j["__metadata__"] = metadata;
  uint64_t offset = 0;
  for (const auto& [name, ap] : tensors) {
    const Array& a = *ap;
    if (name == "__metadata__") throw std::invalid_argument("tensor named '__metadata__'");
    if (a.bytes.size() != static_cast<size_t>(a.numel()) * dtype_size(a.dtype))
      throw std::invalid_argument("write_safetensors: tensor '" + name + "' of shape " +
                                  a.shape_str() + " holds " + std::to_string(a.bytes.size()) +
                                  " bytes");
    j[name] = {{"dtype", st_name(a.dtype)},
               {"shape", a.shape},
               {"data_offsets", {offset, offset + a.bytes.size()}}};
    offset += a.bytes.size();
  }
  std::string header = j.dump();
  // Padding to 8 bytes keeps every tensor of the data section aligned for its dtype.
  header.append((8 - header.size() % 8) % 8, ' ');
  write_file_atomic(path, [&](const std::string& tmp) {
    File f(std::fopen(tmp.c_str(), "wb"), &std::fclose);
    if (!f) throw InputError(path + ": cannot create (" + std::strerror(errno) + ")");
    uint8_t len8[8];
    uint64_t hl = header.size();
    for (int i = 0; i < 8; ++i) len8[i] = static_cast<uint8_t>(hl >> (8 * i));
    bool ok = std::fwrite(len8, 1, 8, f.get()) == 8 &&
              std::fwrite(header.data(), 1, header.size(), f.get()) == header.size();
    for (auto it = tensors.begin(); ok && it != tensors.end(); ++it)
      ok = std::fwrite(it->second->bytes.data(), 1, it->second->bytes.size(), f.get()) ==
           it->second->bytes.size();
    ok = ok && std::fflush(f.get()) == 0 && ::fsync(fileno(f.get())) == 0;
    if (!ok) throw InputError(path + ": write failed (" + std::strerror(errno) + ")");
    FILE* raw = f.release();
    if (std::fclose(raw) != 0) throw InputError(path + ": write failed on close");
  });
}

}  // namespace haptic
