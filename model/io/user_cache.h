#pragma once
// The user's cache folder for haptic-vk: $XDG_CACHE_HOME/haptic-vk, else $HOME/.cache/haptic-vk;
// "" when neither is set. The detector models and the CPU path's GEMM table live under it (the
// engine's pipeline cache follows the same rule on its own: engine/ knows nothing of model/).
#include <string>

namespace haptic {

std::string user_cache_dir();

}  // namespace haptic
