#include "host/windows.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace haptic {

std::vector<Window> make_windows(int64_t n, int T) {
  if (T < 1) throw std::invalid_argument("make_windows: window length " + std::to_string(T));
  if (n < 1) throw std::invalid_argument("make_windows: no frames");
  const int64_t stride = T > 1 ? T - 1 : 1;
  std::vector<Window> out;
  for (int64_t start = 0;; start += stride) {
    Window w;
    w.first_real_slot = (out.empty() || T == 1) ? 0 : 1;
    w.frames.resize(T);
    for (int s = 0; s < T; ++s) w.frames[s] = std::min(start + s, n - 1);
    out.push_back(std::move(w));
    if (start + T >= n) break;
  }
  return out;
}

std::vector<SlotRef> write_back(const std::vector<Window>& windows, int64_t n) {
  std::vector<SlotRef> ref(n, SlotRef{-1, -1});
  for (size_t k = 0; k < windows.size(); ++k) {
    const Window& w = windows[k];
    for (size_t s = w.first_real_slot; s < w.frames.size(); ++s)
      ref.at(w.frames[s]) = SlotRef{int64_t(k), int64_t(s)};
  }
  for (int64_t f = 0; f < n; ++f)
    if (ref[f].window < 0)
      throw std::logic_error("write_back: frame " + std::to_string(f) + " is in no window");
  return ref;
}

}  // namespace haptic
