#include "model/ref/heads_ref.h"

#include "model/ref/ops_ref.h"

namespace haptic::ref {

namespace {

const std::string kH = "mano_head.";

// Y (N, out) = X·Wᵀ + b + init (init broadcast over rows).
std::vector<float> head(const Linear& l, const std::vector<float>& init, const float* X, int N) {
  std::vector<float> y(size_t(N) * l.out);
  linear(X, l.w.data(), l.bias(), y.data(), N, l.out, l.in);
  add_row(y.data(), init.data(), N, l.out);
  return y;
}

}  // namespace

HeadsRef::HeadsRef(const Weights& w)
    : c_(w.config.dec), focal_(w.config.focal_length), image_size_(w.config.image_size) {
  const int D = c_.dim;
  pose_ = take_linear(w, kH + "decpose", c_.npose, D, true);
  shape_ = take_linear(w, kH + "decshape", c_.nbetas, D, true);
  cam_ = take_linear(w, kH + "deccam", c_.ncam, D, true);
  aux_ = take_linear(w, kH + "decaux", c_.aux_dim, D, true);
  init_pose_ = take(w, kH + "init_hand_pose", {1, c_.npose});
  init_betas_ = take(w, kH + "init_betas", {1, c_.nbetas});
  init_cam_ = take(w, kH + "init_cam", {1, c_.ncam});
  init_aux_ = take(w, kH + "init_aux", {1, c_.aux_dim});
}

void HeadsRef::run(const std::vector<float>& token, int N, NetOutputs& out) const {
  const int J = c_.npose / 6;
  out.N = N;
  out.token_out = token;
  out.pred_hand_pose_6d = head(pose_, init_pose_, token.data(), N);
  out.betas = head(shape_, init_betas_, token.data(), N);
  out.pred_cam = head(cam_, init_cam_, token.data(), N);
  out.pred_depth = head(aux_, init_aux_, token.data(), N);

  std::vector<float> R(size_t(N) * J * 9);
  rot6d_to_matrix(out.pred_hand_pose_6d.data(), R.data(), int64_t(N) * J);
  out.global_orient.resize(size_t(N) * 9);
  out.hand_pose.resize(size_t(N) * (J - 1) * 9);
  for (int n = 0; n < N; ++n) {
    const float* r = R.data() + size_t(n) * J * 9;
    std::copy(r, r + 9, out.global_orient.begin() + size_t(n) * 9);
    std::copy(r + 9, r + size_t(J) * 9, out.hand_pose.begin() + size_t(n) * (J - 1) * 9);
  }

  fill_camera_translations(out, focal_, image_size_, c_.aux_dim);
}

}  // namespace haptic::ref
