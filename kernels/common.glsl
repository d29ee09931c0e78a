// Shared helpers for the compute shaders.
#ifndef HAPTIC_COMMON_GLSL
#define HAPTIC_COMMON_GLSL

// erf from erfc(z) = t·exp(−z² − 1.26551223 + t·P(t)), t = 1/(1 + z/2) (Numerical Recipes'
// erfcc): fractional error below 1.2e-7 everywhere, so GELU's error stays at float32 rounding.
// GLSL has no erf of its own.
float haptic_erf(float x) {
  float z = abs(x);
  float t = 1.0 / (1.0 + 0.5 * z);
  float p = -1.26551223 + t * (1.00002368 + t * (0.37409196 + t * (0.09678418 +
            t * (-0.18628806 + t * (0.27886807 + t * (-1.13520398 + t * (1.48851587 +
            t * (-0.82215223 + t * 0.17087277))))))));
  float erfc_z = t * exp(-z * z + p);
  float r = 1.0 - erfc_z;
  return x >= 0.0 ? r : -r;
}

// Exact (erf) GELU, as torch.nn.GELU() with approximate='none'.
float haptic_gelu(float x) { return 0.5 * x * (1.0 + haptic_erf(x * 0.70710678118654752)); }

#endif
