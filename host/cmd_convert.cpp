// `haptic convert`: a PyTorch / Lightning checkpoint to the engine's safetensors weight file,
// read directly in C++ (no Python). Dimensions come from tensor shapes; head counts, which
// shapes cannot tell, from options, --config, the checkpoint's hyper_parameters, or the
// released defaults, in that order.
#include "host/cli_checks.h"
#include "host/command.h"
#include "model/io/checkpoint.h"
#include "model/io/config_yaml.h"
#include "model/io/weights.h"
#include "model/mano/mano_model.h"

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace haptic {

namespace {

struct Opts {
  std::string checkpoint, out, dtype = "f32", config, mano;
  std::vector<std::string> allow_globals;
  int vit_heads = 0, dec_heads = 0, dec_dim_head = 0;
};

void run_convert(const Opts& o) {
  CheckpointOptions co;
  co.allow_globals = o.allow_globals;
  co.keep = [](const std::string& k) { return !is_training_only_key(k); };
  Checkpoint ck = read_checkpoint(o.checkpoint, co);

  ConfigHints hints = ck.hints;
  std::vector<std::string> sources;
  if (!hints.source.empty()) sources.push_back(hints.source);
  if (!o.config.empty()) {
    hints.override_with(read_config_yaml(o.config));
    sources.push_back(o.config);
  }
  ConfigHints cli;
  if (o.vit_heads) cli.vit_heads = o.vit_heads;
  if (o.dec_heads) cli.dec_heads = o.dec_heads;
  if (o.dec_dim_head) cli.dec_dim_head = o.dec_dim_head;
  if (o.vit_heads || o.dec_heads || o.dec_dim_head) sources.push_back("the command line");
  hints.override_with(cli);
  hints.source.clear();
  for (size_t i = 0; i < sources.size(); ++i) hints.source += (i ? ", " : "") + sources[i];

  Weights w;
  w.source = o.checkpoint;
  std::vector<std::string> notes;
  w.config = infer_config(ck.state_dict, hints, o.checkpoint, &notes);
  for (const auto& n : notes) std::fprintf(stderr, "haptic convert: note: %s\n", n.c_str());
  w.tensors = std::move(ck.state_dict);
  if (!o.mano.empty()) {
    // The user's own hand model replaces whatever mano.* buffers the checkpoint carries.
    for (auto it = w.tensors.begin(); it != w.tensors.end();)
      it = it->first.rfind("mano.", 0) == 0 ? w.tensors.erase(it) : std::next(it);
    for (auto& [k, a] : load_mano(o.mano).to_arrays("mano.")) w.tensors[k] = std::move(a);
  }
  check_weight_keys(w.tensors, w.config, o.checkpoint);
  save_weights(o.out, w, o.dtype == "f16" ? DType::F16 : DType::F32);

  int64_t params = 0;
  for (const auto& s : expected_tensors(w.config)) {
    int64_t n = 1;
    for (int64_t d : s.shape) n *= d;
    params += n;
  }
  std::printf("wrote %s: %zu tensors (%lld network parameters, %s), %zu checkpoint entries "
              "dropped\nconfig %s\n",
              o.out.c_str(), w.tensors.size(), static_cast<long long>(params), o.dtype.c_str(),
              ck.skipped.size(), config_to_string(w.config).c_str());
}

const Command kConvert("convert", [](CLI::App& app) {
  auto* c = app.add_subcommand(
      "convert", "PyTorch/Lightning checkpoint (.ckpt) to a safetensors weight file, no Python");
  auto o = std::make_shared<Opts>();
  c->add_option("--checkpoint", o->checkpoint, "the .ckpt (torch.save zip format)")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("--out", o->out, "the .safetensors file to write")->required();
  c->add_option("--dtype", o->dtype, "f32 or f16 for the network's weights")
      ->check(CLI::IsMember({"f32", "f16"}));
  c->add_option("--config", o->config,
                "the official config.yaml beside the checkpoint (head counts)")
      ->check(CLI::ExistingFile);
  c->add_option("--mano", o->mano,
                "MANO_RIGHT.pkl (or a safetensors/npz hand model) to store as mano.*")
      ->check(CLI::ExistingFile);
  c->add_option("--allow-global", o->allow_globals,
                "MODULE.NAME: accept this pickle global as inert data (at your own risk: "
                "only for checkpoints you trust)");
  c->add_option("--vit-heads", o->vit_heads, "ViT attention heads (overrides --config)")
      ->check(whole_number(1, 4096, "1 or more heads"));
  c->add_option("--dec-heads", o->dec_heads, "decoder attention heads (overrides --config)")
      ->check(whole_number(1, 4096, "1 or more heads"));
  c->add_option("--dec-dim-head", o->dec_dim_head, "decoder head width (overrides --config)")
      ->check(whole_number(1, 1 << 16, "a width of 1 or more"));
  c->callback([o] { run_convert(*o); });
});

}  // namespace

}  // namespace haptic
