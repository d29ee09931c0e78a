#pragma once
// One device call of `haptic batch` that adapts to the device's memory: the clips as one call,
// or, where the device runs out of memory (hvk::OutOfDeviceMemory: the heap or its budget
// cannot hold the call's activations), in two halves, recursively, and fewer clips per call
// from then on. Grouping changes no result (each clip's outputs depend on that clip alone), so
// only the speed changes. A single clip that does not fit is the engine's error: what was
// needed and what the heap holds.
#include "host/run_pipeline.h"

#include <cstddef>

namespace haptic {

// `limit`: the most clips per call the batch groups; lowered to what ran when a call had to be
// split (one line on stderr the first time it drops, unless quiet).
std::vector<ClipOut> run_clips_fitting(Network& net, const ManoModel& mano,
                                       const std::vector<const ClipTensors*>& clips, int T,
                                       size_t& limit, bool quiet);

}  // namespace haptic
