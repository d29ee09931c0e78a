#pragma once
// NumPy .npy and .npz (zip of .npy; stored or deflated members) through libzip.
// Errors are InputError naming the file, the member and what was expected.
#include "model/io/array.h"

#include <string>

namespace haptic {

Array read_npy_bytes(const void* data, size_t size, const std::string& where);
std::vector<uint8_t> write_npy_bytes(const Array& a);

// The numeric members. Text members (numpy 'U'/'S' dtypes, e.g. a JSON string saved beside
// the arrays) are not arrays: they are skipped here and read by read_npz_strings. Any other
// dtype (object, complex, structured) is an error naming the member.
ArrayMap read_npz(const std::string& path);
// The text members holding one string each (0-d or one-element), as UTF-8.
std::map<std::string, std::string> read_npz_strings(const std::string& path);
// Writes under a temporary name and renames, so the file appears whole or not at all. Each
// string becomes a 0-d numpy unicode member (np.load(...)['side'] == 'left').
void write_npz(const std::string& path, const ArrayMap& arrays, bool compress = true,
               const std::map<std::string, std::string>& strings = {});

// Fetches `key` from `m` or throws InputError("<where>: missing array '<key>'").
const Array& require(const ArrayMap& m, const std::string& key, const std::string& where);
// The same and checks the shape (-1 matches any extent).
const Array& require(const ArrayMap& m, const std::string& key, const std::vector<int64_t>& shape,
                     const std::string& where);
// The same and checks the dtype too.
const Array& require(const ArrayMap& m, const std::string& key, DType dtype,
                     const std::vector<int64_t>& shape, const std::string& where);

}  // namespace haptic
