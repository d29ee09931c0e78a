#pragma once
// Trust on hardware no test has run on: when a device is set up, each kernel family the
// device will use runs once on a small fixed problem against its CPU twin (model/ref); a
// variant that disagrees is not used on that device for the rest of the process, the next one
// of its family is checked and used instead (one line on stderr says so), and a family with
// no variant left stops the set-up with an error. Auto (ops::MatmulKernel::Auto, attention's
// per-device choice) then resolves to what passed; a kernel forced by the caller is used as
// asked. `haptic devices` prints the result.
//
// Families and their variants, best first (only those the device can run):
// "CPU devices" below means DeviceInfo::cpu_kernels: a CPU device not under the GPU profile
// (engine/device_profile.h). Problems reach the kernels' edges: more than one workgroup row and
// column, M <= 8, K tails, the GELU and residual epilogues, more keys than a workgroup, 136
// output channels.
//   matmul f32:   lanes (CPU devices) or tiled (GPUs), then generic
//   matmul f16w:  coop (matrix units), then lanes or tiled, then generic (fp16 weights;
//                 names matmul_coop, matmul_lanes_f16w, ...)
//   attention:    rows (CPU devices), then generic
//   layernorm:    rows (CPU devices), then layernorm (the generic one)
//   conv:         lanes (CPU devices) or tiled (GPUs), then the other (the detector's conv2d
//                 and depthwise)
//   mano:         mano_skin_lp (CPU devices), then mano_skin (the generic one); on the
//                 synthetic hand of MANO's sizes (model/mano/synthetic_hand.h)
// A variant whose shader did not run on the check's problem (the op's own fallback took over:
// a texel buffer past maxTexelBufferElements, a subgroup too small, no cooperative matrix) is
// reported "not supported" with the shaders that did run, and the next one is checked.
// HAPTIC_SELF_CHECK_FORCE_FAIL=<variant>[,<variant>...] (e.g. matmul_lanes) corrupts those
// variants' results before the comparison, to test the fallback.
// Cost, measured on lavapipe (2-core EPYC, load ~10): 16 ms of dispatches once the pipelines
// exist; creating them 1.5-2 s, most of which the network would spend anyway (the problems use
// the ViT's specialisations: bias-only matmul blocks, 80-dimension heads, 1280 columns).
// With the MANO family (same machine under load ~5, four builds beside it): 123 ms of checks
// once the pipelines exist; a cold start (no Mesa shader cache, no pipeline cache file) took
// 49 s, most of it LLVM compiling mano_skin_lp's 16×8 register blocks, which a run with MANO
// compiles anyway and both caches keep for the next start. SwiftShader: 2.4 s for a cold
// check and a warm one together.
// With the edge problems (three matmuls, attention over 150 keys, a 136-channel conv; same
// machine, load ~3.5): 49 ms of checks once the pipelines exist; 0.6-1.0 s for the first check
// of a process with the pipeline cache file (`haptic devices`); cold (no Mesa shader cache, no
// pipeline cache) 40.7 s natively and 5.0 s under HAPTIC_VK_PROFILE=gpu (no mano_skin_lp);
// SwiftShader 0.6-0.7 s warm.
#include "engine/context.h"
#include "model/ops/detector_ops.h"
#include "model/ops/ops.h"

#include <set>
#include <string>
#include <vector>

namespace haptic::ops {

class Device;

struct VariantCheck {
  std::string variant;      // "matmul_lanes", "matmul_coop_f16w", "attention_rows", ...
  std::string ran;          // the shaders the check dispatched, e.g. "matmul_lp"
  bool supported = true;    // the variant's own shader was among them
  bool pass = false;        // supported and within tolerance
  double error_over_tolerance = 0;  // worst output's |error| / its tolerance
};

struct FamilyCheck {
  std::string family;               // "matmul f32", ..., "conv", "mano"
  std::string used;                 // the variant Auto uses on the device
  std::string used_shaders;         // what that variant's check dispatched
  std::vector<VariantCheck> tried;  // best first, until one passed
  // A supported variant disagreed with the CPU reference.
  bool fell_back() const {
    for (const auto& t : tried)
      if (t.supported && !t.pass) return true;
    return false;
  }
};

struct SelfCheck {
  std::string device;
  std::vector<FamilyCheck> families;
  double ms = 0;  // wall time of the whole check, pipeline creation included
};

// The device's self-check: run at the first call for the device in this process (forced
// failures from HAPTIC_SELF_CHECK_FORCE_FAIL), the same result afterwards. Throws
// std::runtime_error when a family has no variant that agrees with the CPU reference.
const SelfCheck& self_check(Device& d);

// Runs the check now with these variants' results corrupted, replacing any earlier result
// for the device (tests).
SelfCheck run_self_check(Device& d, const std::set<std::string>& force_fail);

// Forgets every device's result: Auto resolves as if no check had run (tests).
void forget_self_checks();

// What Auto resolves to on a device: the self-check's choice where it ran, else `preferred`.
MatmulKernel checked_matmul(const hvk::DeviceInfo& d, bool w_f16, MatmulKernel preferred);
bool checked_attention_rows(const hvk::DeviceInfo& d, bool preferred);
bool checked_layernorm_rows(const hvk::DeviceInfo& d, bool preferred);
ConvKernel checked_conv(const hvk::DeviceInfo& d, ConvKernel preferred);
bool checked_mano_lp(const hvk::DeviceInfo& d, bool preferred);

// "mano: uses mano_skin (ran mano_gather, mano_pose, mano_skin) | mano_skin_lp not supported
// (ran ...), mano_skin pass (worst error 0.02 x tolerance)"
std::string describe(const FamilyCheck& f);

}  // namespace haptic::ops
