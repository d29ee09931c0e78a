#include "host/cli_checks.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>

namespace haptic {

CLI::Validator finite_number(bool positive, const std::string& what) {
  return CLI::Validator(
      [positive, what](std::string& v) -> std::string {
        char* end = nullptr;
        const double x = std::strtod(v.c_str(), &end);
        if (v.empty() || *end != '\0') return "expected a number (" + what + "), got '" + v + "'";
        if (!std::isfinite(x) || std::fabs(x) > 3.0e38) return "expected a finite number (" + what + "), got " + v;
        if (positive && !(x > 0)) return "expected a number > 0 (" + what + "), got " + v;
        return "";
      },
      positive ? "NUMBER > 0" : "NUMBER");
}

CLI::Validator whole_number(long lo, long hi, const std::string& expected, const std::string& label) {
  return CLI::Validator(
      [lo, hi, expected](std::string& v) -> std::string {
        char* end = nullptr;
        errno = 0;
        const long x = std::strtol(v.c_str(), &end, 10);
        if (v.empty() || *end != '\0' || errno) return "expected a whole number (" + expected + "), got '" + v + "'";
        if (x < lo || x > hi) return "expected " + expected + ", got " + v;
        return "";
      },
      label);
}

CLI::Validator video_size_check() {
  return CLI::Validator(
      [](std::string& v) -> std::string {
        char* end = nullptr;
        const long x = std::strtol(v.c_str(), &end, 10);
        if (v.empty() || *end != '\0' || !(x == 0 || (x >= 16 && x <= 16384)))
          return "expected 0 (the video's size) or 16..16384 pixels, got '" + v + "'";
        return "";
      },
      "PIXELS");
}

CLI::Validator fraction_check(const std::string& what) {
  return CLI::Validator(
      [what](std::string& v) -> std::string {
        char* end = nullptr;
        const double x = std::strtod(v.c_str(), &end);
        if (v.empty() || *end != '\0' || !(x > 0 && x <= 1))
          return "expected " + what + " in (0, 1], got '" + v + "'";
        return "";
      },
      "FRACTION");
}

}  // namespace haptic
