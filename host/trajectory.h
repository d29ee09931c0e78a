#pragma once
// Network outputs to camera space (SPEC §4): the per-frame translation of the hand from the
// crop camera (s, u_x, u_y) and the predicted depth, by weak-to-full or by HaPTIC's depth chain
// across windows; camera-space points and their reprojection. float32 throughout, as the
// official code computes it.
#include "host/boxes_file.h"

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace haptic {

enum class Uplift { Haptic, Weak2Full };

// f = sqrt(W^2 + H^2), principal point (W/2, H/2).
Intrinsics default_intrinsics(int width, int height);

// Each value from the flag when given, else from the boxes file, else the default; fy defaults
// to fx (it is carried to the outputs but the formulas use fx for both axes, as the official
// code does).
struct IntrinsicsFlags {
  std::optional<float> fx, fy, cx, cy;
};
// InputError unless every given value is finite and fx, fy are > 0 (a zero or negative focal
// length puts the hand behind the camera or at infinity; NaN spreads through every output).
// `prefix` starts each message ("--", "manifest.txt:3: ").
void check_intrinsics_flags(const IntrinsicsFlags& flags, const std::string& prefix);
Intrinsics resolve_intrinsics(const IntrinsicsFlags& flags, const std::optional<Intrinsics>& file,
                              int width, int height);

struct CameraSetup {
  int width = 0, height = 0;
  Intrinsics intr;
  bool left = false;  // the network saw the mirrored frame: c_x <- W - c_x in the formulas
};

// What one window slot contributes: the network's crop camera and depth, and the frame's
// (smoothed) box centre in the original, unmirrored frame.
struct SlotInput {
  float s = 0, ux = 0, uy = 0;
  float depth = 0;  // d-hat
  float centre_x = 0, centre_y = 0;
};

struct UpliftWindow {
  std::vector<SlotInput> slots;  // T
  float box_size = 0;            // the window's mean crop side (window_box_size)
};

using Vec3 = std::array<float, 3>;

// Translation (t_x, t_y, t_z) of each slot of each window, in the camera the network saw (for
// a left hand: the mirrored one; to_camera mirrors back). Weak2Full: t_z = 2 f / (box_size s).
// Haptic: z0 = the first slot's weak-to-full t_z, d_t = d-hat_t - d-hat_0 + z0 per window, the
// next window's z0 = this window's last d; t_z = d_t and the box scale b = 2 f / t_z.
std::vector<std::vector<Vec3>> uplift(const std::vector<UpliftWindow>& windows, Uplift mode,
                                      const CameraSetup& cam);

// The same one window at a time, for results wanted while later windows are still running
// (the overlay drawn beside the network): next(w_k) gives what uplift() gives for window k.
class UpliftChain {
 public:
  UpliftChain(Uplift mode, const CameraSetup& cam) : mode_(mode), cam_(cam) {}
  std::vector<Vec3> next(const UpliftWindow& w);

 private:
  Uplift mode_;
  CameraSetup cam_;
  size_t k_ = 0;
  float z0_ = 0;
};

// t_x, t_y for a box scale b (= box_size * s, or 2 f / t_z): u + 2 (c - W/2) / b - 2 (p - W/2) / b.
Vec3 translation(const SlotInput& in, float b, float tz, const CameraSetup& cam);

// X_c = P + t for `n` points (n x 3), then x -> -x for a left hand.
void to_camera(const float* points, size_t n, const Vec3& t, bool left, float* out);

// u = f X / Z + p_x, v = f Y / Z + p_y (f = fx for both axes): n x 2.
void project(const float* camera_points, size_t n, const Intrinsics& intr, float* uv);

// A left hand's mesh is mirrored, so its triangles' winding is reversed: (a, b, c) -> (a, c, b).
std::vector<int64_t> faces_for_side(const std::vector<int64_t>& faces, bool left);

}  // namespace haptic
