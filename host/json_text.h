#pragma once
// JSON text a user gave us (boxes, keypoints), parsed with errors that say where: nlohmann's
// parse errors count bytes and carry a long prefix, which we turn into "line L, column C".
#include <nlohmann/json.hpp>

#include <string>

namespace haptic {

// "line L, column C" of a byte offset of `text` (1-based offsets, as nlohmann reports them).
std::string line_column(const std::string& text, size_t byte);

// Throws InputError("<path>: malformed JSON at line L, column C: <why>") on a syntax error and
// names the token of a number too large for a double.
nlohmann::json parse_json_text(const std::string& text, const std::string& path);

}  // namespace haptic
