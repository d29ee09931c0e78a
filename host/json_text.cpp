#include "host/json_text.h"

#include "model/io/array.h"

#include <algorithm>

namespace haptic {

std::string line_column(const std::string& text, size_t byte) {
  size_t end = std::min(byte == 0 ? 0 : byte - 1, text.size());
  size_t line = 1, col = 1;
  for (size_t i = 0; i < end; ++i) {
    if (text[i] == '\n') ++line, col = 1;
    else ++col;
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(col);
}

nlohmann::json parse_json_text(const std::string& text, const std::string& path) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    std::string msg = e.what();
    // Keep nlohmann's explanation, drop its "[json.exception...] parse error at ...:" prefix.
    size_t colon = msg.find(": ", msg.find("parse error"));
    std::string why = colon == std::string::npos ? msg : msg.substr(colon + 2);
    throw InputError(path + ": malformed JSON at " + line_column(text, e.byte) + ": " + why);
  } catch (const nlohmann::json::out_of_range& e) {
    // A number too large for a double (1e999): nlohmann gives the token but not its place.
    std::string msg = e.what();
    size_t q = msg.find('\'');
    std::string token = q == std::string::npos ? "" : msg.substr(q + 1, msg.rfind('\'') - q - 1);
    size_t at = token.empty() ? std::string::npos : text.find(token);
    std::string where = at == std::string::npos ? "" : " at " + line_column(text, at + 1);
    throw InputError(path + ": malformed JSON" + where + ": the number '" + token +
                     "' is not finite (expected a finite number)");
  }
}

}  // namespace haptic
