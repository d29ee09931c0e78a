#pragma once
// A track's frames cut into network windows (SPEC §3.6): T frames each, stride T - 1 (one frame
// of overlap, which carries the depth chain of §4 across windows), the last window padded by
// repeating the track's last frame.
#include <cstdint>
#include <vector>

namespace haptic {

struct Window {
  std::vector<int64_t> frames;  // frame index of each of the T slots
  int64_t first_real_slot = 0;  // slots written back start here (0 for the first window, else 1)
};

// Windows covering frames 0..n-1; T >= 1 (T = 1 has no overlap: stride 1).
std::vector<Window> make_windows(int64_t n, int T);

struct SlotRef {
  int64_t window = 0;
  int64_t slot = 0;
};

// Which window slot each frame's result comes from. Results are written window by window,
// positions 0..T-1 for the first window and 1..T-1 for the others, a later write replacing an
// earlier one: a frame shared by two windows keeps the earlier window's result, and the last
// frame, when padded, takes the last padded slot's.
std::vector<SlotRef> write_back(const std::vector<Window>& windows, int64_t n);

}  // namespace haptic
