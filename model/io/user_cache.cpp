#include "model/io/user_cache.h"

#include <cstdlib>
#include <filesystem>

namespace haptic {

std::string user_cache_dir() {
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x)
    return (std::filesystem::path(x) / "haptic-vk").string();
  if (const char* h = std::getenv("HOME"); h && *h)
    return (std::filesystem::path(h) / ".cache" / "haptic-vk").string();
  return "";
}

}  // namespace haptic
