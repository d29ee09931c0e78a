#include "host/batch/instance_id.h"

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <random>

#include <unistd.h>

namespace haptic {

namespace {

std::string random_hex() {
  std::random_device rd;  // the system's random source (getrandom), not a PID- or time-seeded one
  char buf[16];
  std::snprintf(buf, sizeof buf, "%08x", unsigned(rd()));
  return buf;
}

}  // namespace

const std::string& host_name_for_files() {
  static const std::string name = [] {
    char buf[256] = {};
    std::string h;
    if (::gethostname(buf, sizeof buf - 1) == 0)
      for (const char* c = buf; *c; ++c) h += std::isalnum((unsigned char)*c) || *c == '-' || *c == '_' ? *c : '_';
    return h.empty() ? std::string("host") : h;
  }();
  return name;
}

const std::string& instance_id() {
  static const std::string id = host_name_for_files() + "." + std::to_string(::getpid()) + "." + random_hex();
  return id;
}

std::string unique_name_part() {
  return host_name_for_files() + "." + std::to_string(::getpid()) + "." + random_hex();
}

bool parse_instance_id(const std::string& id, std::string* host, long* pid) {
  const size_t r = id.rfind('.');
  if (r == std::string::npos || r == 0) return false;
  const size_t p = id.rfind('.', r - 1);
  if (p == std::string::npos || p == 0) return false;
  const std::string rnd = id.substr(r + 1), num = id.substr(p + 1, r - p - 1);
  if (rnd.size() != 8 || num.empty()) return false;
  for (char c : rnd)
    if (!std::isxdigit((unsigned char)c)) return false;
  for (char c : num)
    if (!std::isdigit((unsigned char)c)) return false;
  if (host) *host = id.substr(0, p);
  if (pid) *pid = std::strtol(num.c_str(), nullptr, 10);
  return true;
}

}  // namespace haptic
