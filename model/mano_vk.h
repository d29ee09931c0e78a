#pragma once
// MANO linear blend skinning on Vulkan (SPEC §2), three dispatches: per item (rest joints,
// pose feature, forward kinematics), per vertex (blend shapes, correctives, skinning), and the
// output joints. CPU twin: model/ref/mano_ref.h.
#include "model/mano/mano_model.h"
#include "model/ops/device.h"

namespace haptic {

class ManoVk {
 public:
  // Uploads the model into `weights` once, laid out for the skinning kernel of the device: on
  // CPU devices (lavapipe) kernels/mano_skin_lp.comp where its texel buffers fit the device's
  // limits and the self-check let it through, elsewhere mano_skin.comp (whose layout is always
  // uploaded: a call whose activations do not fit as texels falls back to it).
  // HAPTIC_MANO_KERNEL=generic|lp forces one, for tests and benchmarks comparing them (lp still
  // only where it fits; Recorder::shaders_run() says what ran).
  ManoVk(const ManoModel& m, ops::Device& dev, hvk::Arena& weights);
  const ManoModel& model() const { return m_; }

  struct Out {
    hvk::Slice vertices;  // (N, V, 3)
    hvk::Slice joints;    // (N, K, 3), the model's output order
    hvk::Slice joints16;  // (N, J, 3)
  };
  // R: (N, J, 3, 3) row-major at element r_off; betas: row n at b_off + n·ldb (so the network's
  // readout buffer can be read in place).
  Out record(ops::Gpu& g, hvk::Arena& acts, const hvk::Slice& R, uint32_t r_off,
             const hvk::Slice& betas, uint32_t b_off, uint32_t ldb, int N) const;

 private:
  ManoModel m_;
  bool lp_ = false;  // mano_skin_lp.comp: posedirs_lp_ as (V, 3, P4), the feature in rows of P4
  uint32_t p4_ = 0;  // 9(J−1) rounded up to 4
  hvk::Slice j_template_, j_shapedirs_, parents_, v_template_, shapedirs_, posedirs_, posedirs_lp_, weights_,
      joint_map_, tips_;
};

}  // namespace haptic
