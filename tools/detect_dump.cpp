// detect_dump IN.npz OUT.npz: runs the tracker's MediaPipe calculators (host/detect/) on raw model
// outputs in IN.npz and writes every stage, so tests/py/test_detect_calculators.py can compare
// them with its independent Python port (tests/py/mediapipe_calculators.py). Stages run when
// their inputs are present:
//   palm  palm_regressors (N,2016,18), palm_logits (N,2016), palm_pad (N,4) l,t,r,b,
//         palm_image (N,2) width,height
//         -> decoded (D,20), nms (M,20), palm_dets (M,20), palm_rects (M,6): rows start with the
//            case index; detections then xmin, ymin, width, height, score, 7 x (x, y); rects
//            then cx, cy, w, h, rotation
//   lm    lm_xyz (L,63), lm_world (L,63), lm_rect (L,5), lm_pad (L,4), lm_image (L,2)
//         -> lm_norm (L,63), lm_world_out (L,63), lm_next (L,5)
#include "host/detect/hand_landmarks.h"
#include "host/detect/palm_detections.h"
#include "model/io/npz.h"

#include <cstdio>
#include <exception>

using namespace haptic;
using namespace haptic::detect;

namespace {

void push_det(std::vector<float>& rows, int c, const PalmDetection& d) {
  rows.insert(rows.end(), {float(c), d.xmin, d.ymin, d.width, d.height, d.score});
  rows.insert(rows.end(), d.keypoints.begin(), d.keypoints.end());
}

Array rows_array(const std::vector<float>& rows, int64_t width) {
  return Array::f32({int64_t(rows.size()) / width, width}, rows);
}

void palm_stage(const ArrayMap& in, ArrayMap& out, const std::string& where) {
  const Array& reg = require(in, "palm_regressors", {-1, kPalmAnchors, kPalmCoords}, where);
  const int64_t n = reg.dim(0);
  const auto r = reg.to_f32();
  const auto lg = require(in, "palm_logits", {n, kPalmAnchors}, where).to_f32();
  const auto pad = require(in, "palm_pad", {n, 4}, where).to_f32();
  const auto img = require(in, "palm_image", {n, 2}, where).to_i64();
  std::vector<float> decoded, nms, dets, rects;
  for (int64_t c = 0; c < n; ++c) {
    PalmRaw raw;
    raw.regressors.assign(r.begin() + c * kPalmAnchors * kPalmCoords,
                          r.begin() + (c + 1) * kPalmAnchors * kPalmCoords);
    raw.logits.assign(lg.begin() + c * kPalmAnchors, lg.begin() + (c + 1) * kPalmAnchors);
    auto d = decode_palms(raw);
    for (const auto& x : d) push_det(decoded, int(c), x);
    auto m = weighted_nms(d, 0.3f);
    for (const auto& x : m) push_det(nms, int(c), x);
    const Letterbox lb{pad[4 * c], pad[4 * c + 1], pad[4 * c + 2], pad[4 * c + 3]};
    auto full = palm_detections(raw, lb);
    for (const auto& x : full) {
      push_det(dets, int(c), x);
      const NormRect q = palm_to_rect(x, int(img[2 * c]), int(img[2 * c + 1]));
      rects.insert(rects.end(), {float(c), q.cx, q.cy, q.w, q.h, q.rot});
    }
  }
  out["decoded"] = rows_array(decoded, 20);
  out["nms"] = rows_array(nms, 20);
  out["palm_dets"] = rows_array(dets, 20);
  out["palm_rects"] = rows_array(rects, 6);
}

void landmark_stage(const ArrayMap& in, ArrayMap& out, const std::string& where) {
  const Array& xyz_a = require(in, "lm_xyz", {-1, 63}, where);
  const int64_t n = xyz_a.dim(0);
  const auto xyz = xyz_a.to_f32();
  const auto world = require(in, "lm_world", {n, 63}, where).to_f32();
  const auto rect = require(in, "lm_rect", {n, 5}, where).to_f32();
  const auto pad = require(in, "lm_pad", {n, 4}, where).to_f32();
  const auto img = require(in, "lm_image", {n, 2}, where).to_i64();
  std::vector<float> norm, wout, next;
  for (int64_t c = 0; c < n; ++c) {
    LandmarkRaw raw{};
    std::copy_n(xyz.begin() + 63 * c, 63, raw.xyz.begin());
    std::copy_n(world.begin() + 63 * c, 63, raw.world.begin());
    const NormRect roi{rect[5 * c], rect[5 * c + 1], rect[5 * c + 2], rect[5 * c + 3], rect[5 * c + 4]};
    const Letterbox lb{pad[4 * c], pad[4 * c + 1], pad[4 * c + 2], pad[4 * c + 3]};
    const HandLandmarks lm = project_landmarks(raw, roi, lb);
    norm.insert(norm.end(), lm.norm.begin(), lm.norm.end());
    wout.insert(wout.end(), lm.world.begin(), lm.world.end());
    const NormRect q = landmarks_to_rect(lm.norm, int(img[2 * c]), int(img[2 * c + 1]));
    next.insert(next.end(), {q.cx, q.cy, q.w, q.h, q.rot});
  }
  out["lm_norm"] = rows_array(norm, 63);
  out["lm_world_out"] = rows_array(wout, 63);
  out["lm_next"] = rows_array(next, 5);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: detect_dump IN.npz OUT.npz\n");
    return 2;
  }
  try {
    const ArrayMap in = read_npz(argv[1]);
    ArrayMap out;
    if (in.count("palm_regressors")) palm_stage(in, out, argv[1]);
    if (in.count("lm_xyz")) landmark_stage(in, out, argv[1]);
    write_npz(argv[2], out);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "detect_dump: %s\n", e.what());
    return 1;
  }
  return 0;
}
