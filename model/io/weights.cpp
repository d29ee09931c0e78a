#include "model/io/weights.h"

#include "model/io/safetensors.h"

#include <algorithm>
#include <fstream>
#include <set>

namespace haptic {

namespace {

const std::string kVit = "backbone.";
const std::string kHead = "mano_head.";
const std::string kDec = "mano_head.transformer.transformer.";

bool starts_with(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }

// Official keys that exist in every checkpoint but that inference does not read (see
// fixtures/keys_full.txt): the aux-width frame table and the weight that multiplies the zero
// query token.
const std::set<std::string>& known_unused() {
  static const std::set<std::string> s = {"mano_head.transformer.pos_enc_f.pos_table",
                                          "mano_head.transformer.to_token_embedding.weight"};
  return s;
}

}  // namespace

const Array& Weights::get(const std::string& key) const {
  auto it = tensors.find(key);
  if (it == tensors.end()) throw InputError(source + ": missing tensor '" + key + "'");
  return it->second;
}

const Array& Weights::get(const std::string& key, const std::vector<int64_t>& shape) const {
  auto it = tensors.find(key);
  if (it == tensors.end())
    throw InputError(source + ": missing tensor '" + key + "' (expected shape " + shape_str(shape) + ")");
  if (it->second.shape != shape)
    throw InputError(source + ": tensor '" + key + "' has shape " + it->second.shape_str() +
                     ", the configuration expects " + shape_str(shape));
  return it->second;
}

std::vector<TensorSpec> expected_tensors(const ModelConfig& c) {
  std::vector<TensorSpec> t;
  auto add = [&](std::string k, std::vector<int64_t> s) { t.push_back({std::move(k), std::move(s)}); };
  const int64_t C = c.vit.embed_dim, P = c.vit.patch, M = c.vit.mlp_dim;
  add(kVit + "pos_embed", {1, 1 + c.vit.tokens(), C});
  add(kVit + "patch_embed.proj.weight", {C, 3, P, P});
  add(kVit + "patch_embed.proj.bias", {C});
  for (int i = 0; i < c.vit.depth; ++i) {
    const std::string b = kVit + "blocks." + std::to_string(i) + ".";
    add(b + "norm1.weight", {C});
    add(b + "norm1.bias", {C});
    add(b + "attn.qkv.weight", {3 * C, C});
    add(b + "attn.qkv.bias", {3 * C});
    add(b + "attn.proj.weight", {C, C});
    add(b + "attn.proj.bias", {C});
    add(b + "norm2.weight", {C});
    add(b + "norm2.bias", {C});
    add(b + "mlp.fc1.weight", {M, C});
    add(b + "mlp.fc1.bias", {M});
    add(b + "mlp.fc2.weight", {C, M});
    add(b + "mlp.fc2.bias", {C});
  }
  add(kVit + "last_norm.weight", {C});
  add(kVit + "last_norm.bias", {C});

  const auto& d = c.dec;
  const int64_t D = d.dim, I = d.inner(), X = d.context_dim, F = d.mlp_dim;
  add(kHead + "init_hand_pose", {1, d.npose});
  add(kHead + "init_betas", {1, d.nbetas});
  add(kHead + "init_cam", {1, d.ncam});
  add(kHead + "init_aux", {1, d.aux_dim});
  add(kHead + "transformer.pos_embedding", {1, 1, D});
  add(kHead + "transformer.to_token_embedding.bias", {D});
  auto norm = [&](const std::string& p) {
    add(p + "norm.weight", {D});
    add(p + "norm.bias", {D});
  };
  auto self_attn = [&](const std::string& p) {
    norm(p);
    add(p + "fn.to_qkv.weight", {3 * I, D});
    add(p + "fn.to_out.0.weight", {D, I});
    add(p + "fn.to_out.0.bias", {D});
  };
  auto cross_attn = [&](const std::string& p) {
    norm(p);
    add(p + "fn.to_kv.weight", {2 * I, X});
    add(p + "fn.to_q.weight", {I, D});
    add(p + "fn.to_out.0.weight", {D, I});
    add(p + "fn.to_out.0.bias", {D});
  };
  for (int i = 0; i < d.depth; ++i) {
    const std::string l = kDec + "layers." + std::to_string(i) + ".";
    self_attn(l + "0.");
    cross_attn(l + "1.");
    norm(l + "2.");
    add(l + "2.fn.net.0.weight", {F, D});
    add(l + "2.fn.net.0.bias", {F});
    add(l + "2.fn.net.3.weight", {D, F});
    add(l + "2.fn.net.3.bias", {D});
  }
  for (int i = 0; i < d.depth; ++i) self_attn(kDec + "cross_view_layers." + std::to_string(i) + ".0.");
  for (int i = 0; i < d.depth; ++i) cross_attn(kDec + "global_layers." + std::to_string(i) + ".0.");
  add(kDec + "pos_enc_f.pos_table", {1, d.pos_table_len, D});
  add(kHead + "decpose.weight", {d.npose, D});
  add(kHead + "decpose.bias", {d.npose});
  add(kHead + "decshape.weight", {d.nbetas, D});
  add(kHead + "decshape.bias", {d.nbetas});
  add(kHead + "deccam.weight", {d.ncam, D});
  add(kHead + "deccam.bias", {d.ncam});
  add(kHead + "decaux.weight", {d.aux_dim, D});
  add(kHead + "decaux.bias", {d.aux_dim});
  return t;
}

bool is_training_only_key(const std::string& key) {
  static const char* prefixes[] = {"discriminator.", "backbone_bg.", "optimizer", "ema.",
                                   "model_ema.", "lr_scheduler"};
  if (key == "initialized") return true;
  for (const char* p : prefixes)
    if (starts_with(key, p)) return true;
  return false;
}

namespace {

void check_shapes(const ArrayMap& t, const ModelConfig& c, const std::string& where) {
  std::vector<std::string> missing;
  for (const auto& spec : expected_tensors(c)) {
    auto it = t.find(spec.key);
    if (it == t.end()) {
      missing.push_back(spec.key);
      continue;
    }
    if (it->second.shape != spec.shape)
      throw InputError(where + ": tensor '" + spec.key + "' has shape " + it->second.shape_str() +
                       ", the configuration needs " + shape_str(spec.shape));
  }
  if (!missing.empty()) {
    std::string list;
    for (size_t i = 0; i < missing.size() && i < 20; ++i) list += (i ? ", " : "") + missing[i];
    if (missing.size() > 20) list += ", ... (" + std::to_string(missing.size() - 20) + " more)";
    throw InputError(where + ": " + std::to_string(missing.size()) + " missing tensor(s): " + list);
  }
}

void check_unexpected(const ArrayMap& t, const ModelConfig& c, const std::string& where) {
  std::set<std::string> expected;
  for (const auto& s : expected_tensors(c)) expected.insert(s.key);
  std::vector<std::string> extra;
  for (const auto& [k, a] : t)
    if (!expected.count(k) && !starts_with(k, "mano.") && !known_unused().count(k)) extra.push_back(k);
  if (extra.empty()) return;
  std::string list;
  for (size_t i = 0; i < extra.size() && i < 20; ++i) list += (i ? ", " : "") + extra[i];
  if (extra.size() > 20) list += ", ... (" + std::to_string(extra.size() - 20) + " more)";
  throw InputError(where + ": " + std::to_string(extra.size()) +
                   " unexpected tensor(s) for this configuration: " + list);
}

}  // namespace

void check_weight_keys(const ArrayMap& t, const ModelConfig& c, const std::string& where) {
  check_shapes(t, c, where);
  check_unexpected(t, c, where);
}

ModelConfig infer_config(const ArrayMap& t, const ConfigHints& hints, const std::string& where,
                         std::vector<std::string>* notes) {
  auto shape = [&](const std::string& key, size_t rank) -> const std::vector<int64_t>& {
    auto it = t.find(key);
    if (it == t.end()) throw InputError(where + ": missing tensor '" + key + "'");
    if (it->second.shape.size() != rank)
      throw InputError(where + ": tensor '" + key + "' has shape " + it->second.shape_str() +
                       ", expected " + std::to_string(rank) + " dimensions");
    return it->second.shape;
  };
  auto count = [&](const std::string& prefix, const std::string& suffix) {
    int n = 0;
    while (t.count(prefix + std::to_string(n) + suffix)) ++n;
    if (n == 0) throw InputError(where + ": missing tensor '" + prefix + "0" + suffix + "'");
    return n;
  };
  auto note = [&](const std::string& s) {
    if (notes) notes->push_back(s);
  };
  auto to_int = [](int64_t v) { return static_cast<int>(v); };

  ModelConfig c;
  const auto& pw = shape(kVit + "patch_embed.proj.weight", 4);
  c.vit.embed_dim = to_int(pw[0]);
  if (pw[1] != 3 || pw[2] != pw[3])
    throw InputError(where + ": tensor '" + kVit + "patch_embed.proj.weight' has shape " +
                     shape_str(pw) + ", expected (embed, 3, patch, patch)");
  c.vit.patch = to_int(pw[2]);
  c.vit.depth = count(kVit + "blocks.", ".norm1.weight");
  c.vit.mlp_dim = to_int(shape(kVit + "blocks.0.mlp.fc1.weight", 2)[0]);
  const auto& pe = shape(kVit + "pos_embed", 3);
  if (pe[1] != 1 + c.vit.tokens())
    throw InputError(where + ": tensor '" + kVit + "pos_embed' has " + std::to_string(pe[1]) +
                     " rows, but a " + std::to_string(c.vit.img_h) + "x" +
                     std::to_string(c.vit.img_w) + " image with patch " +
                     std::to_string(c.vit.patch) + " and padding " + std::to_string(c.vit.pad) +
                     " gives " + std::to_string(c.vit.tokens()) + " patches + 1");
  // The released head counts are only known to hold at the released widths: elsewhere a
  // default could divide the width and still be wrong (64 = 16 x 4 as well as 4 x 16).
  constexpr int kReleasedEmbed = 1280, kReleasedInner = 512;
  const std::string vit_key = kVit + "patch_embed.proj.weight";
  if (hints.vit_heads) {
    c.vit.num_heads = *hints.vit_heads;
    if (c.vit.embed_dim % c.vit.num_heads != 0)
      throw InputError(where + ": tensor '" + vit_key + "' gives embed width " +
                       std::to_string(c.vit.embed_dim) + ", which " +
                       std::to_string(c.vit.num_heads) + " ViT heads (from " + hints.source +
                       ") do not divide");
  } else if (c.vit.embed_dim == kReleasedEmbed) {
    c.vit.num_heads = 16;
    note("ViT head count not given; using the released model's 16 heads");
  } else {
    throw InputError(where + ": tensor '" + vit_key + "' gives ViT embed width " +
                     std::to_string(c.vit.embed_dim) + ", not the released 1280, so the released "
                     "16 heads cannot be assumed; pass the model's config.yaml with --config "
                     "(MODEL.BACKBONE.VIT.num_heads) or --vit-heads");
  }

  auto& d = c.dec;
  d.dim = to_int(shape(kHead + "transformer.pos_embedding", 3)[2]);
  d.depth = count(kDec + "layers.", ".0.norm.weight");
  d.mlp_dim = to_int(shape(kDec + "layers.0.2.fn.net.0.weight", 2)[0]);
  const std::string qkey = kDec + "layers.0.1.fn.to_q.weight";
  const auto& kv = shape(kDec + "layers.0.1.fn.to_kv.weight", 2);
  d.context_dim = to_int(kv[1]);
  const int inner = to_int(shape(qkey, 2)[0]);
  const bool hinted = hints.dec_heads || hints.dec_dim_head;
  if (hints.dec_heads && hints.dec_dim_head) {
    d.heads = *hints.dec_heads;
    d.dim_head = *hints.dec_dim_head;
  } else if (hints.dec_heads) {
    d.heads = *hints.dec_heads;
    d.dim_head = inner % d.heads == 0 ? inner / d.heads : 0;
  } else if (hints.dec_dim_head) {
    d.dim_head = *hints.dec_dim_head;
    d.heads = inner % d.dim_head == 0 ? inner / d.dim_head : 0;
  } else if (inner == kReleasedInner) {
    d.heads = 8;
    d.dim_head = 64;
    note("decoder head count not given; using the released model's 8 heads x 64");
  } else {
    throw InputError(where + ": tensor '" + qkey + "' has " + std::to_string(inner) +
                     " rows (attention inner width), not the released 512 = 8 heads x 64, so "
                     "the head count cannot be assumed; pass the model's config.yaml with "
                     "--config (MODEL.MANO_HEAD.TRANSFORMER_DECODER.heads, .dim_head) or "
                     "--dec-heads/--dec-dim-head");
  }
  if (hinted && (d.heads <= 0 || d.dim_head <= 0 || d.heads * d.dim_head != inner))
    throw InputError(where + ": tensor '" + qkey + "' has " + std::to_string(inner) +
                     " rows (attention inner width), which does not match decoder heads " +
                     std::to_string(d.heads) + " x dim_head " + std::to_string(d.dim_head) +
                     " (from " + hints.source + ")");
  d.npose = to_int(shape(kHead + "decpose.weight", 2)[0]);
  d.nbetas = to_int(shape(kHead + "decshape.weight", 2)[0]);
  d.ncam = to_int(shape(kHead + "deccam.weight", 2)[0]);
  d.aux_dim = to_int(shape(kHead + "decaux.weight", 2)[0]);
  d.pos_table_len = to_int(shape(kDec + "pos_enc_f.pos_table", 3)[1]);
  if (hints.num_frames) {
    d.num_frames = *hints.num_frames;
  } else {
    d.num_frames = 8;
    note("training window not given; using the released default of 8 frames");
  }
  try {
    c.validate();
  } catch (const InputError& e) {
    throw InputError(where + ": " + e.what());
  }
  check_shapes(t, c, where);
  return c;
}

namespace {

// The command that turns a checkpoint into a weight file, for messages.
std::string convert_hint(const std::string& path) {
  std::string out = path;
  const size_t dot = out.rfind('.');
  if (dot != std::string::npos && out.find('/', dot) == std::string::npos) out.resize(dot);
  return "convert it with `haptic convert --checkpoint " + path + " --out " + out +
         ".safetensors` (add --mano MANO_RIGHT.pkl to carry the hand model)";
}

// A PyTorch checkpoint read as safetensors fails on a meaningless header length. Once a file
// has failed to read as safetensors (so a weight file is never misjudged), its first bytes or
// its name say whether it is one: torch.save's zip (PK\3\4), a bare pickle (0x80, protocol).
bool looks_like_checkpoint(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  unsigned char head[2] = {0, 0};
  f.read(reinterpret_cast<char*>(head), 2);
  const bool zip = f.gcount() == 2 && head[0] == 'P' && head[1] == 'K';
  const bool pickle = f.gcount() == 2 && head[0] == 0x80 && head[1] >= 2 && head[1] <= 5;
  const auto ends = [&](const char* e) {
    const size_t n = std::char_traits<char>::length(e);
    return path.size() >= n && path.compare(path.size() - n, n, e) == 0;
  };
  return zip || pickle || ends(".ckpt") || ends(".pt") || ends(".pth");
}

// read(path), with a checkpoint's failure turned into the command that converts it.
template <class Read>
Safetensors read_weight_file(const std::string& path, Read read) {
  try {
    return read(path);
  } catch (const InputError&) {
    if (looks_like_checkpoint(path))
      throw InputError(path + ": a PyTorch checkpoint, not a safetensors weight file; " + convert_hint(path));
    throw;
  }
}

// The checks of a weight file that need only its header: its configuration, and every
// expected tensor present with its shape and a float dtype.
ModelConfig checked_config(const Safetensors& st, const std::string& path) {
  auto it = st.metadata.find("haptic_config");
  if (it == st.metadata.end())
    throw InputError(path + ": no 'haptic_config' in the safetensors metadata; " + convert_hint(path));
  const ModelConfig c = config_from_string(it->second, path + ": metadata 'haptic_config'");
  check_weight_keys(st.tensors, c, path);
  for (const auto& s : expected_tensors(c)) {
    DType dt = st.tensors.at(s.key).dtype;
    if (dt != DType::F32 && dt != DType::F16)
      throw InputError(path + ": tensor '" + s.key + "' is " + dtype_name(dt) +
                       ", expected float32 or float16");
  }
  return c;
}

}  // namespace

ModelConfig check_weights_file(const std::string& path) {
  return checked_config(read_weight_file(path, read_safetensors_header), path);
}

Weights load_weights(const std::string& path) {
  Safetensors st = read_weight_file(path, read_safetensors);
  Weights w;
  w.source = path;
  w.config = checked_config(st, path);
  w.tensors = std::move(st.tensors);
  return w;
}

void save_weights(const std::string& path, const Weights& w, DType dtype) {
  if (dtype != DType::F32 && dtype != DType::F16)
    throw std::invalid_argument(std::string("save_weights: dtype ") + dtype_name(dtype) +
                                " (expected float32 or float16)");
  ArrayMap cast;  // only the tensors whose dtype changes are copied
  std::map<std::string, const Array*> out;
  for (const auto& [k, a] : w.tensors) {
    const bool floating = a.dtype == DType::F32 || a.dtype == DType::F64 ||
                          a.dtype == DType::F16 || a.dtype == DType::BF16;
    if (floating && !starts_with(k, "mano.") && a.dtype != dtype)
      out[k] = &cast.emplace(k, a.cast(dtype)).first->second;
    else
      out[k] = &a;
  }
  write_safetensors(path, out, {{"haptic_config", config_to_string(w.config)}, {"format", "pt"}});
}

}  // namespace haptic
