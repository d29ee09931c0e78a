#pragma once
// PyTorch / Lightning zip checkpoints (torch.save since 1.6), read without Python: the pickle
// goes through the restricted unpickler, tensors are rebuilt from the zip's storages, and only
// `state_dict` is taken. Globals fall in three classes: the tensor machinery (interpreted),
// data-only classes that Lightning/Hydra/yacs checkpoints carry outside the weights (kept as
// inert placeholders), and everything else, which refuses the file unless the user allowed it.
#include "model/io/array.h"
#include "model/io/config_yaml.h"

#include <functional>
#include <string>
#include <vector>

namespace haptic {

struct CheckpointOptions {
  // "module.name" entries the user allows at their own risk (--allow-global); they become
  // inert placeholders like the built-in data-only classes.
  std::vector<std::string> allow_globals;
  // Which state_dict keys to materialise (all when empty); the others are never copied.
  std::function<bool(const std::string& key)> keep;
};

struct Checkpoint {
  ArrayMap state_dict;                 // contiguous, in the stored dtype
  std::vector<std::string> skipped;    // state_dict entries that are not tensors, or not kept
  ConfigHints hints;                   // what hyper_parameters say (cfg.MODEL...), if anything
};

Checkpoint read_checkpoint(const std::string& path, const CheckpointOptions& options = {});

// Whether the built-in policy accepts module.name (tensor machinery or data-only class).
bool checkpoint_global_allowed(const std::string& module, const std::string& name);

}  // namespace haptic
