// libFuzzer target: see targets.h.
#include "tests/fuzz/targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  haptic::fuzz::tflite_model(data, size);
  return 0;
}
