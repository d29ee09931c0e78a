#include "host/batch/fitting_call.h"

#include "engine/vk.h"

#include <algorithm>
#include <cstdio>

namespace haptic {

std::vector<ClipOut> run_clips_fitting(Network& net, const ManoModel& mano,
                                       const std::vector<const ClipTensors*>& clips, int T,
                                       size_t& limit, bool quiet) {
  try {
    return run_clips(net, mano, clips, T);
  } catch (const hvk::OutOfDeviceMemory& e) {
    if (clips.size() <= 1) throw;
    const size_t half = (clips.size() + 1) / 2;
    if (half < limit) {
      if (!quiet)
        std::fprintf(stderr, "haptic batch: a call of %zu clips does not fit the device's memory (%s); "
                     "%zu clips per call from now on\n", clips.size(), e.what(), half);
      limit = half;
    }
    const std::vector<const ClipTensors*> a(clips.begin(), clips.begin() + std::ptrdiff_t(half)),
        b(clips.begin() + std::ptrdiff_t(half), clips.end());
    std::vector<ClipOut> out = run_clips_fitting(net, mano, a, T, limit, quiet);
    std::vector<ClipOut> rest = run_clips_fitting(net, mano, b, T, limit, quiet);
    for (auto& r : rest) out.push_back(std::move(r));
    return out;
  }
}

}  // namespace haptic
