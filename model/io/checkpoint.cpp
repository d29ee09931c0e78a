#include "model/io/checkpoint.h"

#include "model/io/pickle.h"
#include "model/io/zip_archive.h"

#include <algorithm>
#include <cstring>
#include <map>
#include <optional>
#include <set>
#include <unordered_map>

namespace haptic {

namespace {

using pickle::Kind;
using pickle::Value;

// (i) what we interpret: tensor rebuilding and the typed storages.
const std::map<std::string, DType>& storage_types() {
  static const std::map<std::string, DType> m = {
      {"FloatStorage", DType::F32},  {"DoubleStorage", DType::F64}, {"HalfStorage", DType::F16},
      {"BFloat16Storage", DType::BF16}, {"LongStorage", DType::I64}, {"IntStorage", DType::I32},
      {"ShortStorage", DType::I16},  {"CharStorage", DType::I8},    {"ByteStorage", DType::U8},
      {"BoolStorage", DType::Bool}};
  return m;
}

const std::set<std::string>& machinery() {
  static const std::set<std::string> s = {
      "collections.OrderedDict", "torch._utils._rebuild_tensor_v2",
      "torch._utils._rebuild_parameter", "torch._utils._rebuild_parameter_with_state"};
  return s;
}

// (ii) data-only classes found outside state_dict in real Lightning / Hydra / yacs checkpoints.
// They are never instantiated: they become placeholders holding their arguments and state.
const std::set<std::string>& data_only() {
  static const std::set<std::string> s = {
      "omegaconf.dictconfig.DictConfig", "omegaconf.listconfig.ListConfig",
      "omegaconf.base.ContainerMetadata", "omegaconf.base.Metadata", "omegaconf.base.Node",
      "omegaconf.nodes.AnyNode", "omegaconf.nodes.StringNode", "omegaconf.nodes.IntegerNode",
      "omegaconf.nodes.FloatNode", "omegaconf.nodes.BooleanNode", "omegaconf.nodes.EnumNode",
      "omegaconf.nodes.BytesNode", "omegaconf.nodes.PathNode", "omegaconf.nodes.ValueNode",
      "pytorch_lightning.utilities.parsing.AttributeDict",
      "lightning_fabric.utilities.data.AttributeDict",
      "lightning.fabric.utilities.data.AttributeDict",
      "lightning.pytorch.utilities.parsing.AttributeDict", "yacs.config.CfgNode",
      "typing.Any", "collections.defaultdict", "collections.Counter", "collections.deque",
      "builtins.set", "builtins.frozenset", "builtins.dict", "builtins.list", "builtins.tuple",
      "builtins.object", "builtins.int", "builtins.float", "builtins.str", "builtins.bool",
      "builtins.bytes", "builtins.bytearray", "builtins.complex", "builtins.slice",
      "builtins.range", "copyreg._reconstructor", "argparse.Namespace",
      "pathlib.PosixPath", "pathlib.WindowsPath", "pathlib.PurePosixPath",
      "pathlib.PureWindowsPath", "pathlib.Path", "datetime.datetime", "datetime.date",
      "datetime.time", "datetime.timedelta", "datetime.timezone", "decimal.Decimal",
      "uuid.UUID", "numpy.dtype", "numpy.ndarray", "numpy.core.multiarray.scalar",
      "numpy.core.multiarray._reconstruct", "numpy._core.multiarray.scalar",
      "numpy._core.multiarray._reconstruct", "torch.device", "torch.Size",
      "torch.float32", "torch.float16", "torch.bfloat16", "torch.float64", "torch.int64",
      "torch.int32", "torch.bool", "torch.uint8"};
  return s;
}

struct StorageRef {
  std::string key;
  DType dtype;
  int64_t numel;
};

StorageRef storage_of(const Value* pid, const std::string& where) {
  // ('storage', torch.FloatStorage, '<key>', '<location>', numel)
  const Value* t = pid->args;
  if (!t || t->kind != Kind::Tuple || t->items.size() < 5 || !t->items[0]->is_str() ||
      t->items[0]->text() != "storage")
    throw InputError(where + ": persistent id is not ('storage', type, key, location, numel)");
  const Value* type = t->items[1];
  const Value* key = t->items[2];
  const Value* numel = t->items[4];
  if (type->kind != Kind::Global || !key->is_str() || numel->kind != Kind::Int || numel->i < 0)
    throw InputError(where + ": malformed storage persistent id");
  const std::string prefix = "torch.";
  auto it = type->s.rfind(prefix, 0) == 0 ? storage_types().find(type->s.substr(prefix.size()))
                                          : storage_types().end();
  if (it == storage_types().end())
    throw InputError(where + ": unsupported storage type '" + type->s + "'");
  return {key->text(), it->second, numel->i};
}

std::vector<int64_t> int_tuple(const Value* v, const std::string& what, const std::string& where) {
  if (!v || (v->kind != Kind::Tuple && v->kind != Kind::List))
    throw InputError(where + ": " + what + " is not a tuple of integers");
  std::vector<int64_t> out;
  for (const Value* e : v->items) {
    if (e->kind != Kind::Int || e->i < 0)
      throw InputError(where + ": " + what + " holds a non-integer or negative entry");
    out.push_back(e->i);
  }
  return out;
}

struct TensorView {
  StorageRef storage;
  int64_t offset = 0;
  std::vector<int64_t> size, stride;
};

bool contiguous(const TensorView& t) {
  int64_t expect = 1;
  for (size_t i = t.size.size(); i-- > 0;) {
    if (t.size[i] != 1 && t.stride[i] != expect) return false;
    expect *= t.size[i];
  }
  return true;
}

// Whether the view is exactly the storage's elements in order (the common case).
bool whole_storage(const TensorView& t, const ByteBuffer& storage) {
  int64_t n = 1;
  for (int64_t d : t.size) n *= d;
  return t.offset == 0 && n == t.storage.numel && contiguous(t) &&
         storage.size() >= static_cast<size_t>(n) * dtype_size(t.storage.dtype);
}

// A state_dict value is a tensor when it is _rebuild_tensor_v2(...) or a parameter wrapping one.
bool as_tensor(const Value* v, TensorView& out, const std::string& where) {
  if (v->kind != Kind::Object) return false;
  if (v->s == "torch._utils._rebuild_parameter" ||
      v->s == "torch._utils._rebuild_parameter_with_state") {
    if (!v->args || v->args->items.empty())
      throw InputError(where + ": _rebuild_parameter without a tensor");
    return as_tensor(v->args->items[0], out, where);
  }
  if (v->s != "torch._utils._rebuild_tensor_v2") return false;
  const auto& a = v->args->items;
  if (a.size() < 4 || a[0]->kind != Kind::PersistentId || a[1]->kind != Kind::Int)
    throw InputError(where + ": _rebuild_tensor_v2 arguments are not (storage, offset, size, "
                             "stride, ...)");
  out.storage = storage_of(a[0], where);
  out.offset = a[1]->i;
  out.size = int_tuple(a[2], "size", where);
  out.stride = int_tuple(a[3], "stride", where);
  if (out.offset < 0 || out.size.size() != out.stride.size())
    throw InputError(where + ": size and stride differ in length, or the offset is negative");
  // Every extent, stride and offset comes from the file: the element count and the last
  // element reached must be computed without overflow before anything is allocated or read.
  int64_t n = 1, last = out.offset;
  bool overflow = false;
  for (size_t i = 0; i < out.size.size(); ++i) {
    overflow = overflow || __builtin_mul_overflow(n, out.size[i], &n);
    int64_t reach = 0;
    if (out.size[i] > 0)
      overflow = overflow || __builtin_mul_overflow(out.size[i] - 1, out.stride[i], &reach) ||
                 __builtin_add_overflow(last, reach, &last);
  }
  if (overflow || n > (int64_t{1} << 40))
    throw InputError(where + ": view size, stride and offset describe an implausibly large tensor");
  if (n > 0 && last >= out.storage.numel)
    throw InputError(where + ": view at offset " + std::to_string(out.offset) + " reaches element " +
                     std::to_string(last) + " of a storage of " + std::to_string(out.storage.numel));
  // A view can hold more elements than its storage only by repeating them (stride 0, as
  // expand() makes); weights never do, and materialising one could take any amount of memory.
  if (n > out.storage.numel)
    throw InputError(where + ": view of " + std::to_string(n) + " elements over a storage of " +
                     std::to_string(out.storage.numel) + " (expanded views are not supported)");
  return true;
}

// Copies the strided view into a contiguous array, checking every element lies in the storage.
Array materialise(const TensorView& t, const ByteBuffer& storage, const std::string& where) {
  Array a;
  a.dtype = t.storage.dtype;
  a.shape = t.size;
  const size_t esz = dtype_size(a.dtype);
  const int64_t n = a.numel();
  a.bytes.resize(static_cast<size_t>(n) * esz);
  if (n == 0) return a;
  int64_t last = t.offset;
  for (size_t i = 0; i < t.size.size(); ++i) last += (t.size[i] - 1) * t.stride[i];
  if (last >= t.storage.numel)
    throw InputError(where + ": view of shape " + a.shape_str() + " at offset " +
                     std::to_string(t.offset) + " reaches element " + std::to_string(last) +
                     " of a storage of " + std::to_string(t.storage.numel));
  const size_t nd = t.size.size();
  if (contiguous(t)) {
    std::memcpy(a.bytes.data(), storage.data() + t.offset * esz, a.bytes.size());
    return a;
  }
  std::vector<int64_t> idx(nd, 0);
  for (int64_t k = 0; k < n; ++k) {
    int64_t src = t.offset;
    for (size_t i = 0; i < nd; ++i) src += idx[i] * t.stride[i];
    std::memcpy(a.bytes.data() + k * esz, storage.data() + src * esz, esz);
    for (size_t i = nd; i-- > 0;) {
      if (++idx[i] < t.size[i]) break;
      idx[i] = 0;
    }
  }
  return a;
}

// Hydra's DictConfig keeps its content in state['_content'] and each leaf in a node whose
// state holds '_val'; yacs and Lightning dicts are dict subclasses (their entries). This
// looks through all three to a plain value.
const Value* unwrap(const Value* v) {
  for (int guard = 0; v && v->kind == Kind::Object && guard < 8; ++guard) {
    if (!v->entries.empty()) return v;
    if (v->state && v->state->is_dict_like()) {
      if (const Value* c = v->state->get("_content")) { v = c; continue; }
      if (const Value* c = v->state->get("_val")) { v = c; continue; }
      return v->state;
    }
    return v;
  }
  return v;
}

const Value* lookup(const Value* root, std::initializer_list<const char*> path) {
  const Value* v = unwrap(root);
  for (const char* k : path) {
    if (!v || !v->is_dict_like()) return nullptr;
    v = unwrap(v->get(k));
  }
  return v;
}

std::optional<int> hint_int(const Value* hp, std::initializer_list<const char*> path) {
  const Value* v = lookup(hp, path);
  if (v && v->kind == Kind::Int && v->i > 0 && v->i < (1 << 30)) return static_cast<int>(v->i);
  return std::nullopt;
}

}  // namespace

bool checkpoint_global_allowed(const std::string& module, const std::string& name) {
  const std::string full = module + "." + name;
  if (machinery().count(full) || data_only().count(full)) return true;
  return module == "torch" && storage_types().count(name);
}

Checkpoint read_checkpoint(const std::string& path, const CheckpointOptions& options) {
  ZipReader zip(path);
  if (zip.size() == 0) throw InputError(path + ": empty zip archive, not a torch checkpoint");
  const std::string first = zip.name(0);
  const size_t slash = first.find('/');
  if (slash == std::string::npos || slash == 0)
    throw InputError(path + ": first zip entry '" + first +
                     "' has no top folder; not a torch.save zip checkpoint");
  const std::string top = first.substr(0, slash);
  const int64_t pkl = zip.find(top + "/data.pkl");
  if (pkl < 0) throw InputError(path + ": no '" + top + "/data.pkl' in the archive");
  const int64_t bo = zip.find(top + "/byteorder");
  if (bo >= 0) {
    auto b = zip.read(bo);
    if (std::string(b.begin(), b.end()) != "little")
      throw InputError(path + ": storages are stored big-endian; only little-endian is supported");
  }

  std::set<std::string> extra(options.allow_globals.begin(), options.allow_globals.end());
  pickle::Policy policy;
  policy.allow = [&](const std::string& m, const std::string& n) {
    return checkpoint_global_allowed(m, n) || extra.count(m + "." + n) != 0;
  };
  policy.allow_persistent_ids = true;
  policy.refusal_hint =
      "if you trust this file, allow it with --allow-global MODULE.NAME (at your own risk)";
  const ByteBuffer bytes = zip.read(pkl);
  const std::string where = path + ": " + top + "/data.pkl";
  pickle::Tree tree = pickle::unpickle(bytes.data(), bytes.size(), policy, where);

  const Value* root = tree.root();
  const Value* sd = root->is_dict_like() ? root->get("state_dict") : nullptr;
  const Value* hp = root->is_dict_like() ? root->get("hyper_parameters") : nullptr;
  if (!sd) {
    // A bare torch.save(model.state_dict()) is the state_dict itself.
    TensorView probe;
    if (root->is_dict_like() && !root->entries.empty() &&
        as_tensor(root->entries.front().second, probe, where))
      sd = root;
    else
      throw InputError(where + ": no 'state_dict' in the checkpoint (top level is a " +
                       root->describe() + ")");
  }
  if (!sd->is_dict_like()) throw InputError(where + ": 'state_dict' is a " + sd->describe());

  Checkpoint out;
  if (hp) {
    const Value* cfg = lookup(hp, {"cfg"});
    if (!cfg) cfg = hp;
    out.hints.vit_heads = hint_int(cfg, {"MODEL", "BACKBONE", "VIT", "num_heads"});
    out.hints.dec_heads = hint_int(cfg, {"MODEL", "MANO_HEAD", "TRANSFORMER_DECODER", "heads"});
    out.hints.dec_dim_head =
        hint_int(cfg, {"MODEL", "MANO_HEAD", "TRANSFORMER_DECODER", "dim_head"});
    out.hints.num_frames = hint_int(cfg, {"MODEL", "NUM_FRAMES"});
    out.hints.source = path + " (hyper_parameters)";
  }

  // First pass: which tensors we keep and how many of them use each storage, so a storage is
  // read once, shared by its views, and freed after its last one.
  std::vector<std::pair<std::string, TensorView>> views;
  std::unordered_map<std::string, int> users;
  for (const auto& [k, v] : sd->entries) {
    if (!k->is_str()) throw InputError(where + ": state_dict key is a " + k->describe());
    const std::string key = k->text();
    TensorView t;
    if (!as_tensor(v, t, where + ": state_dict['" + key + "']") ||
        (options.keep && !options.keep(key))) {
      out.skipped.push_back(key);
      continue;
    }
    views.emplace_back(key, t);
    ++users[t.storage.key];
  }
  std::unordered_map<std::string, ByteBuffer> storages;
  for (const auto& [key, t] : views) {
    const std::string tw = where + ": state_dict['" + key + "']";
    auto it = storages.find(t.storage.key);
    if (it == storages.end()) {
      const std::string member = top + "/data/" + t.storage.key;
      const int64_t idx = zip.find(member);
      if (idx < 0) throw InputError(path + ": storage '" + member + "' (for '" + key + "') is missing");
      it = storages.emplace(t.storage.key, zip.read(idx)).first;
    }
    // Checked for every view: two persistent ids may name one storage with different counts
    // or dtypes, and each view is bounded by its own.
    const size_t esz = dtype_size(t.storage.dtype);
    if (static_cast<uint64_t>(t.storage.numel) > it->second.size() / esz)
      throw InputError(path + ": storage '" + top + "/data/" + t.storage.key + "' holds " +
                       std::to_string(it->second.size()) + " bytes, its persistent id says " +
                       (uint64_t(t.storage.numel) <= UINT64_MAX / esz
                            ? std::to_string(uint64_t(t.storage.numel) * esz)
                            : std::string("over 2^64")) +
                       " (" + std::to_string(t.storage.numel) + " elements, for '" + key + "')");
    if (out.state_dict.count(key)) throw InputError(tw + ": key appears twice");
    const bool last = --users[t.storage.key] == 0;
    if (last && whole_storage(t, it->second)) {
      // The only remaining view is the whole storage in order: hand its bytes over.
      Array a;
      a.dtype = t.storage.dtype;
      a.shape = t.size;
      a.bytes = std::move(it->second);
      a.bytes.resize(static_cast<size_t>(a.numel()) * dtype_size(a.dtype));
      out.state_dict.emplace(key, std::move(a));
    } else {
      out.state_dict.emplace(key, materialise(t, it->second, tw));
    }
    if (last) storages.erase(it);
  }
  return out;
}

}  // namespace haptic
