// libFuzzer target: see targets.h.
#include "tests/fuzz/targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  haptic::fuzz::keypoints_json(data, size);
  return 0;
}
