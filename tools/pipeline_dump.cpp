// pipeline_dump IN.npz OUT.npz: runs the CPU stages of `haptic run` that need no network on the
// inputs in IN.npz and writes every stage's results, so tests/py/test_pipeline_refs.py can
// compare them with its Python references. Each stage runs when its inputs are present:
//   boxes   boxes (N,4) f32, has_box (N,) bool [, box_scale () f32, smooth_steps () i64]
//           -> skipped, filled, valid, centre, scale, centre_smooth, scale_smooth, sides, sides_none
//   windows n_frames () i64, window_T () i64 [, win_sides (n_frames,) f32]
//           -> windows (K,T), first_real_slot (K,), write_back (n_frames,2) [, window_box_size (K,)]
//   crops   image (H,W,3) u8, crop_centre (M,2), crop_side (M,), crop_left (M,) bool
//           -> crop_patch (M,256,256,3) u8, crop_tensor (M,3,256,256), full_patch (2,...),
//              full_tensor (2,3,256,256) (right, then left)
//   uplift  pred_cam (K,T,3), pred_depth (K,T), slot_centre (K,T,2), box_size (K,), width,
//           height () i64, left () bool [, intrinsics (4,)] [, points (K,T,P,3)]
//           -> default_intrinsics (4,), transl_<mode> (K,T,3) [, cam_points_<mode>, uv_<mode>]
//              for mode haptic and weak2full
#include "host/preprocess.h"
#include "host/track_boxes.h"
#include "host/trajectory.h"
#include "host/windows.h"
#include "model/io/npz.h"

#include <cstdio>
#include <cstring>
#include <exception>

using namespace haptic;

namespace {

Array u8_array(std::vector<int64_t> shape, const uint8_t* data) {
  Array a;
  a.dtype = DType::U8;
  a.shape = std::move(shape);
  a.bytes.assign(data, data + a.numel());
  return a;
}

float scalar_f(const ArrayMap& in, const char* key, float fallback) {
  return in.count(key) ? in.at(key).to_f32().at(0) : fallback;
}

std::vector<bool> bools(const Array& a) {
  std::vector<bool> out;
  for (double v : a.to_f64()) out.push_back(v != 0);
  return out;
}

void boxes_stage(const ArrayMap& in, ArrayMap& out, const std::string& where) {
  const Array& b = require(in, "boxes", {-1, 4}, where);
  const int64_t n = b.dim(0);
  auto bv = b.to_f32();
  auto has = bools(require(in, "has_box", {n}, where));
  std::vector<std::optional<Box>> boxes(n);
  for (int64_t t = 0; t < n; ++t)
    if (has[t]) boxes[t] = Box{bv[4 * t], bv[4 * t + 1], bv[4 * t + 2], bv[4 * t + 3]};
  std::string why;
  auto filled = fill_gaps(boxes, &why);
  out["skipped"] = Array::boolean({}, {!filled});
  if (!filled) return;
  std::vector<float> fb;
  for (const Box& x : filled->boxes) fb.insert(fb.end(), {x.x1, x.y1, x.x2, x.y2});
  out["filled"] = Array::f32({n, 4}, fb);
  out["valid"] = Array::boolean({n}, filled->valid);
  CentreScale cs = centre_scale(filled->boxes);
  out["centre"] = Array::f32({n, 2}, cs.centre);
  out["scale"] = Array::f32({n, 2}, cs.scale);
  int steps = in.count("smooth_steps") ? int(in.at("smooth_steps").to_i64().at(0)) : 1000;
  CentreScale sm = smooth_official(cs, steps);
  out["centre_smooth"] = Array::f32({n, 2}, sm.centre);
  out["scale_smooth"] = Array::f32({n, 2}, sm.scale);
  const float k = scalar_f(in, "box_scale", 1.0f);
  out["sides"] = Array::f32({n}, crop_sides(sm, k));
  out["sides_none"] = Array::f32({n}, crop_sides(smooth(cs, BoxSmoothing::None), k));
}

void windows_stage(const ArrayMap& in, ArrayMap& out) {
  const int64_t n = in.at("n_frames").to_i64().at(0);
  const int T = int(in.at("window_T").to_i64().at(0));
  auto windows = make_windows(n, T);
  const int64_t K = int64_t(windows.size());
  std::vector<int64_t> w, first, wb;
  for (auto& x : windows) {
    w.insert(w.end(), x.frames.begin(), x.frames.end());
    first.push_back(x.first_real_slot);
  }
  for (auto& r : write_back(windows, n)) wb.insert(wb.end(), {r.window, r.slot});
  out["windows"] = Array::i64({K, T}, w);
  out["first_real_slot"] = Array::i64({K}, first);
  out["write_back"] = Array::i64({n, 2}, wb);
  if (in.count("win_sides")) {
    auto sides = in.at("win_sides").to_f32();
    std::vector<float> bs;
    for (auto& x : windows) bs.push_back(window_box_size(sides, x.frames));
    out["window_box_size"] = Array::f32({K}, bs);
  }
}

void crops_stage(const ArrayMap& in, ArrayMap& out, const std::string& where) {
  const Array& img = require(in, "image", {-1, -1, 3}, where);
  if (img.dtype != DType::U8) throw InputError(where + ": image must be uint8");
  const int H = int(img.dim(0)), W = int(img.dim(1));
  cv::Mat rgb(H, W, CV_8UC3, const_cast<uint8_t*>(img.data<uint8_t>()));
  auto c = require(in, "crop_centre", {-1, 2}, where).to_f32();
  auto side = in.at("crop_side").to_f32();
  auto left = bools(in.at("crop_left"));
  const int64_t M = int64_t(side.size());
  const int64_t S = kCropSize, plane = 3 * S * S;
  std::vector<uint8_t> patches(M * plane);
  std::vector<float> tensors(M * plane);
  for (int64_t i = 0; i < M; ++i) {
    cv::Mat p = crop_patch(rgb, c[2 * i], c[2 * i + 1], side[i], left[i]);
    std::memcpy(patches.data() + i * plane, p.data, plane);
    normalise_patch(p, tensors.data() + i * plane);
  }
  out["crop_patch"] = u8_array({M, S, S, 3}, patches.data());
  out["crop_tensor"] = Array::f32({M, 3, S, S}, tensors);
  std::vector<uint8_t> fp(2 * plane);
  std::vector<float> ft(2 * plane);
  for (int l = 0; l < 2; ++l) {
    cv::Mat p = full_frame_patch(rgb, l == 1);
    std::memcpy(fp.data() + l * plane, p.data, plane);
    full_frame_tensor(rgb, l == 1, ft.data() + l * plane);
  }
  out["full_patch"] = u8_array({2, S, S, 3}, fp.data());
  out["full_tensor"] = Array::f32({2, 3, S, S}, ft);
}

void uplift_stage(const ArrayMap& in, ArrayMap& out, const std::string& where) {
  const Array& pc = require(in, "pred_cam", {-1, -1, 3}, where);
  const int64_t K = pc.dim(0), T = pc.dim(1);
  auto cam = pc.to_f32();
  auto depth = require(in, "pred_depth", {K, T}, where).to_f32();
  auto centre = require(in, "slot_centre", {K, T, 2}, where).to_f32();
  auto box_size = require(in, "box_size", {K}, where).to_f32();
  CameraSetup setup;
  setup.width = int(in.at("width").to_i64().at(0));
  setup.height = int(in.at("height").to_i64().at(0));
  setup.left = bools(in.at("left")).at(0);
  Intrinsics def = default_intrinsics(setup.width, setup.height);
  out["default_intrinsics"] = Array::f32({4}, {def.fx, def.fy, def.cx, def.cy});
  setup.intr = def;
  if (in.count("intrinsics")) {
    auto k = in.at("intrinsics").to_f32();
    setup.intr = Intrinsics{k.at(0), k.at(1), k.at(2), k.at(3)};
  }
  std::vector<UpliftWindow> windows(K);
  for (int64_t k = 0; k < K; ++k) {
    windows[k].box_size = box_size[k];
    for (int64_t s = 0; s < T; ++s) {
      int64_t i = k * T + s;
      windows[k].slots.push_back(SlotInput{cam[3 * i], cam[3 * i + 1], cam[3 * i + 2], depth[i],
                                           centre[2 * i], centre[2 * i + 1]});
    }
  }
  for (auto [mode, name] : {std::pair{Uplift::Haptic, "haptic"}, std::pair{Uplift::Weak2Full, "weak2full"}}) {
    auto t = uplift(windows, mode, setup);
    std::vector<float> tv;
    for (auto& w : t)
      for (auto& v : w) tv.insert(tv.end(), v.begin(), v.end());
    out[std::string("transl_") + name] = Array::f32({K, T, 3}, tv);
    if (!in.count("points")) continue;
    const Array& pts = require(in, "points", {K, T, -1, 3}, where);
    const int64_t P = pts.dim(2);
    auto pv = pts.to_f32();
    std::vector<float> cp(K * T * P * 3), uv(K * T * P * 2);
    for (int64_t k = 0; k < K; ++k)
      for (int64_t s = 0; s < T; ++s) {
        int64_t i = k * T + s;
        to_camera(pv.data() + i * P * 3, P, t[k][s], setup.left, cp.data() + i * P * 3);
        project(cp.data() + i * P * 3, P, setup.intr, uv.data() + i * P * 2);
      }
    out[std::string("cam_points_") + name] = Array::f32({K, T, P, 3}, cp);
    out[std::string("uv_") + name] = Array::f32({K, T, P, 2}, uv);
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: pipeline_dump IN.npz OUT.npz\n");
    return 2;
  }
  try {
    ArrayMap in = read_npz(argv[1]);
    ArrayMap out;
    const std::string where = argv[1];
    if (in.count("boxes")) boxes_stage(in, out, where);
    if (in.count("n_frames")) windows_stage(in, out);
    if (in.count("image")) crops_stage(in, out, where);
    if (in.count("pred_cam")) uplift_stage(in, out, where);
    write_npz(argv[2], out, false);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pipeline_dump: %s\n", e.what());
    return 1;
  }
  return 0;
}
