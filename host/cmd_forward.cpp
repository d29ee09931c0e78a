// `haptic forward`: the bare network on preprocessed window tensors (SPEC §5), for checking a
// weight file or a backend against a reference.
#include "host/backend_choice.h"
#include "host/command.h"
#include "host/precision_choice.h"
#include "host/net_io.h"
#include "model/io/npz.h"
#include "model/io/weights.h"
#include "model/network.h"

#include <chrono>
#include <cstdio>
#include <memory>
#include <string>

namespace haptic {

namespace {

void run_forward(const std::string& weights_path, const std::string& in_path,
                 const std::string& out_path, const std::string& backend, std::string precision) {
  NetworkOptions opt;
  std::string chosen = backend;
  resolve_backend(chosen, -1, false);
  opt.backend = parse_backend(chosen);
  check_precision_backend(precision, chosen);
  const Weights w = load_weights(weights_path);
  resolve_precision(precision, chosen, w.config, false);
  opt.precision = parse_precision(precision);
  const WindowInput in = window_from_arrays(read_npz(in_path), w.config, in_path);
  // A weight file that carries its hand model (mano.*) also gives the MANO outputs.
  const std::optional<ManoModel> mano = mano_from_weights(w);
  const auto t0 = std::chrono::steady_clock::now();
  auto net = make_network(w, opt, mano ? &*mano : nullptr);
  const auto t1 = std::chrono::steady_clock::now();
  const NetOutputs o = net->run(in, true);
  const auto t2 = std::chrono::steady_clock::now();
  write_npz(out_path, outputs_to_arrays(o, w.config));
  using ms = std::chrono::duration<double, std::milli>;
  std::fprintf(stderr, "forward (%s, %s, on %s): B=%d T=%d, prepare %.1f ms, run %.1f ms\n",
               chosen.c_str(), precision.c_str(), net->device_name().c_str(), in.B, in.T, ms(t1 - t0).count(),
               ms(t2 - t1).count());
}

struct Opts {
  std::string weights, in, out, backend = "auto", precision = "f32";
};

const Command kForward("forward", [](CLI::App& app) {
  auto* c = app.add_subcommand("forward", "the bare network on preprocessed window tensors");
  auto o = std::make_shared<Opts>();
  c->add_option("--weights", o->weights, "weights (.safetensors)")->required();
  c->add_option("--inputs", o->in, "npz with img and orig_img, float32 (B,T,3,256,256)")
      ->required();
  c->add_option("--out", o->out,
                "npz to write: feat_crop, feat_full, token_out, pred_hand_pose_6d, "
                "global_orient, hand_pose, betas, pred_cam, pred_depth, pred_cam_t, full_cam_t")
      ->required();
  c->add_option("--backend", o->backend, kBackendHelp)->check(CLI::IsMember({"auto", "vulkan", "cpu"}));
  add_precision_options(*c, o->precision);
  c->callback([o] { run_forward(o->weights, o->in, o->out, o->backend, o->precision); });
});

}  // namespace

}  // namespace haptic
