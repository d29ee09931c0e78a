// `haptic mano`: the MANO layer alone on given rotations and betas (SPEC §2, §5), for checking
// a hand-model file or the LBS backends against a reference.
#include "host/backend_choice.h"
#include "host/command.h"
#include "host/mano_layer.h"
#include "model/io/npz.h"
#include "model/mano/mano_model.h"

#include <memory>
#include <string>

namespace haptic {

namespace {

void run_mano(const std::string& mano_path, const std::string& in_path, const std::string& out_path,
              const std::string& backend) {
  const ManoModel model = load_mano(mano_path);
  const ManoInputs in = mano_inputs(model, read_npz(in_path), in_path);
  std::string chosen = backend;
  resolve_backend(chosen, -1, false);
  write_npz(out_path, run_mano_layer(model, in, chosen));
}

struct Opts {
  std::string mano, in, out, backend = "auto";
};

const Command kMano("mano", [](CLI::App& app) {
  auto* c = app.add_subcommand("mano", "MANO alone on given rotations and betas");
  auto o = std::make_shared<Opts>();
  c->add_option("--mano", o->mano, "hand model: MANO pickle, safetensors with mano.*, or npz")->required();
  c->add_option("--inputs", o->in, "npz with global_orient (N,1,3,3), hand_pose (N,15,3,3), betas (N,10)")
      ->required();
  c->add_option("--out", o->out, "npz to write: vertices (N,778,3), joints (N,21,3)")->required();
  c->add_option("--backend", o->backend, kBackendHelp)->check(CLI::IsMember({"auto", "vulkan", "cpu"}));
  c->callback([o] { run_mano(o->mano, o->in, o->out, o->backend); });
});

}  // namespace

}  // namespace haptic
