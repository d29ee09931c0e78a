#include "host/trajectory.h"

#include "model/io/array.h"
#include "model/mano/mirror.h"

#include <cmath>
#include <cstdio>
#include <utility>
#include <stdexcept>
#include <string>

namespace haptic {

Intrinsics default_intrinsics(int width, int height) {
  Intrinsics k;
  k.fx = float(std::sqrt(double(width) * width + double(height) * height));
  k.fy = k.fx;
  k.cx = float(width) / 2.0f;
  k.cy = float(height) / 2.0f;
  return k;
}

void check_intrinsics_flags(const IntrinsicsFlags& k, const std::string& prefix) {
  const auto text = [](float v) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", double(v));
    return std::string(b);
  };
  for (auto [v, name] : {std::pair{&k.fx, "fx"}, std::pair{&k.fy, "fy"}})
    if (*v && !(std::isfinite(**v) && **v > 0))
      throw InputError(prefix + name + " " + text(**v) + ": expected a finite focal length > 0 in pixels");
  for (auto [v, name] : {std::pair{&k.cx, "cx"}, std::pair{&k.cy, "cy"}})
    if (*v && !std::isfinite(**v))
      throw InputError(prefix + name + " " + text(**v) + ": expected a finite principal point in pixels");
}

Intrinsics resolve_intrinsics(const IntrinsicsFlags& flags, const std::optional<Intrinsics>& file,
                              int width, int height) {
  Intrinsics k = file ? *file : default_intrinsics(width, height);
  if (flags.fx) k.fx = *flags.fx, k.fy = flags.fy ? *flags.fy : *flags.fx;
  if (flags.fy) k.fy = *flags.fy;
  if (flags.cx) k.cx = *flags.cx;
  if (flags.cy) k.cy = *flags.cy;
  return k;
}

Vec3 translation(const SlotInput& in, float b, float tz, const CameraSetup& cam) {
  const float w2 = float(cam.width) / 2.0f, h2 = float(cam.height) / 2.0f;
  // The network saw a mirrored left hand; its box centre mirrors without the image's -1.
  const float cx = cam.left ? float(cam.width) - in.centre_x : in.centre_x;
  const float cy = in.centre_y;
  float tx = in.ux + 2.0f * (cx - w2) / b - 2.0f * (cam.intr.cx - w2) / b;
  float ty = in.uy + 2.0f * (cy - h2) / b - 2.0f * (cam.intr.cy - h2) / b;
  return {tx, ty, tz};
}

namespace {

Vec3 weak_to_full(const SlotInput& in, float box_size, const CameraSetup& cam) {
  const float f = cam.intr.fx;
  float b = box_size * in.s;
  float tz = 2.0f * f / b;
  return translation(in, b, tz, cam);
}

}  // namespace

std::vector<Vec3> UpliftChain::next(const UpliftWindow& w) {
  const size_t k = k_++;
  if (w.slots.empty()) throw std::invalid_argument("uplift: window " + std::to_string(k) + " is empty");
  std::vector<Vec3> out(w.slots.size());
  if (mode_ == Uplift::Weak2Full) {
    for (size_t s = 0; s < w.slots.size(); ++s) out[s] = weak_to_full(w.slots[s], w.box_size, cam_);
    return out;
  }
  const float f = cam_.intr.fx;
  if (k == 0) z0_ = weak_to_full(w.slots[0], w.box_size, cam_)[2];
  const float d0 = w.slots[0].depth;
  float last = z0_;
  for (size_t s = 0; s < w.slots.size(); ++s) {
    float d = w.slots[s].depth - d0 + z0_;
    float b = 2.0f * f / d;
    out[s] = translation(w.slots[s], b, d, cam_);
    last = d;
  }
  z0_ = last;
  return out;
}

std::vector<std::vector<Vec3>> uplift(const std::vector<UpliftWindow>& windows, Uplift mode,
                                      const CameraSetup& cam) {
  UpliftChain chain(mode, cam);
  std::vector<std::vector<Vec3>> out;
  out.reserve(windows.size());
  for (const UpliftWindow& w : windows) out.push_back(chain.next(w));
  return out;
}

void to_camera(const float* points, size_t n, const Vec3& t, bool left, float* out) {
  for (size_t i = 0; i < n; ++i) {
    float x = points[3 * i] + t[0];
    out[3 * i] = left ? -x : x;
    out[3 * i + 1] = points[3 * i + 1] + t[1];
    out[3 * i + 2] = points[3 * i + 2] + t[2];
  }
}

void project(const float* p, size_t n, const Intrinsics& intr, float* uv) {
  const float f = intr.fx;
  for (size_t i = 0; i < n; ++i) {
    uv[2 * i] = f * p[3 * i] / p[3 * i + 2] + intr.cx;
    uv[2 * i + 1] = f * p[3 * i + 1] / p[3 * i + 2] + intr.cy;
  }
}

std::vector<int64_t> faces_for_side(const std::vector<int64_t>& faces, bool left) {
  return left ? reversed_winding(faces) : faces;
}

}  // namespace haptic
