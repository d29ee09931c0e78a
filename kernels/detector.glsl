// Shared pieces of the detector kernels (the MediaPipe Hands TFLite operators): activations,
// fp16 weight reads and the fused epilogue of convolutions.
#ifndef HAPTIC_DETECTOR_GLSL
#define HAPTIC_DETECTOR_GLSL

// tflite::Activation: 0 none, 1 relu, 2 relu6.
float haptic_act(float v, int act) {
  if (act == 1) return max(v, 0.0);
  if (act == 2) return clamp(v, 0.0, 6.0);
  return v;
}
vec4 haptic_act(vec4 v, int act) {
  if (act == 1) return max(v, vec4(0.0));
  if (act == 2) return clamp(v, vec4(0.0), vec4(6.0));
  return v;
}

// PReLU: v ≥ 0 ? v : a·v.
float haptic_prelu(float v, float a) { return v >= 0.0 ? v : a * v; }
vec4 haptic_prelu(vec4 v, vec4 a) { return mix(a * v, v, greaterThanEqual(v, vec4(0.0))); }

#endif
