#include "host/net_io.h"

#include "model/io/npz.h"

namespace haptic {

WindowInput window_from_arrays(const ArrayMap& in, const ModelConfig& c, const std::string& where) {
  const int64_t S = c.image_size;
  const Array& img = require(in, "img", DType::F32, {-1, -1, 3, S, S}, where);
  const int64_t B = img.dim(0), T = img.dim(1);
  if (B < 1 || T < 1)
    throw InputError(where + ": 'img' has shape " + img.shape_str() +
                     ", expected (B, T, 3, " + std::to_string(S) + ", " + std::to_string(S) +
                     ") with B, T >= 1");
  if (T > c.dec.pos_table_len)
    throw InputError(where + ": 'img' has T=" + std::to_string(T) +
                     " frames per clip; the model's frame encoding covers at most " +
                     std::to_string(c.dec.pos_table_len));
  const Array& orig = require(in, "orig_img", DType::F32, {B, T, 3, S, S}, where);
  WindowInput w;
  w.B = int(B);
  w.T = int(T);
  w.img = img.to_f32();
  w.orig_img = orig.to_f32();
  return w;
}

ArrayMap outputs_to_arrays(const NetOutputs& o, const ModelConfig& c) {
  const int64_t N = o.N, J = c.dec.npose / 6;
  ArrayMap m;
  if (!o.feat_crop.empty()) {
    const std::vector<int64_t> s = {N, c.vit.embed_dim, c.vit.grid_h(), c.vit.grid_w()};
    m["feat_crop"] = Array::f32(s, o.feat_crop);
    m["feat_full"] = Array::f32(s, o.feat_full);
  }
  m["token_out"] = Array::f32({N, c.dec.dim}, o.token_out);
  m["pred_hand_pose_6d"] = Array::f32({N, c.dec.npose}, o.pred_hand_pose_6d);
  m["global_orient"] = Array::f32({N, 1, 3, 3}, o.global_orient);
  m["hand_pose"] = Array::f32({N, J - 1, 3, 3}, o.hand_pose);
  m["betas"] = Array::f32({N, c.dec.nbetas}, o.betas);
  m["pred_cam"] = Array::f32({N, 3}, o.pred_cam);
  m["pred_depth"] = Array::f32({N, c.dec.aux_dim}, o.pred_depth);
  m["pred_cam_t"] = Array::f32({N, 3}, o.pred_cam_t);
  m["full_cam_t"] = Array::f32({N, 3}, o.full_cam_t);
  auto points = [&](const char* name, const std::vector<float>& v, int64_t width) {
    if (!v.empty() && N > 0) m[name] = Array::f32({N, int64_t(v.size()) / (N * width), width}, v);
  };
  points("pred_vertices", o.pred_vertices, 3);
  points("pred_keypoints_3d", o.pred_keypoints_3d, 3);
  points("pred_keypoints_2d", o.pred_keypoints_2d, 2);
  return m;
}

}  // namespace haptic
