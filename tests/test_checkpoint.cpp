// Checkpoint reading, configuration inference and the weight file: tiny.ckpt read in C++ equals
// torch's own values (dumped to an npz by Debian's python3 when present); head counts come
// from hints or refuse; load_weights names missing, unexpected and mis-shaped keys.
#include "model/io/checkpoint.h"
#include "model/io/npz.h"
#include "model/io/safetensors.h"
#include "model/io/weights.h"
#include "model/io/zip_archive.h"
#include "tests/testutil.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>

#include <unistd.h>

namespace fs = std::filesystem;
using namespace haptic;

namespace {

using haptic::test::error_of;
using haptic::test::TempDir;



ConfigHints tiny_heads() {
  ConfigHints h;
  h.vit_heads = 4;
  h.dec_heads = 4;
  h.dec_dim_head = 32;
  h.source = "test";
  return h;
}

}  // namespace

TEST(Checkpoint, TinyEqualsTorch) {
  HAPTIC_REQUIRE_FIXTURE(path, "tiny.ckpt");
  if (std::system("/usr/bin/python3 -c 'import torch, numpy' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "/usr/bin/python3 with torch not available";
  TempDir d;
  const std::string script =
      "import sys, torch, numpy as np\n"
      "sd = torch.load(sys.argv[1], map_location='cpu')['state_dict']\n"
      "np.savez(sys.argv[2], **{k: v.contiguous().numpy() for k, v in sd.items()})\n";
  std::ofstream(d / "dump.py") << script;
  ASSERT_EQ(std::system(("/usr/bin/python3 " + (d / "dump.py") + " " + path + " " + (d / "sd.npz")).c_str()), 0);
  const ArrayMap want = read_npz(d / "sd.npz");
  const Checkpoint ck = read_checkpoint(path);
  EXPECT_EQ(ck.state_dict.size(), 145u);
  ASSERT_EQ(ck.state_dict.size(), want.size());
  for (const auto& [k, w] : want) {
    SCOPED_TRACE(k);
    auto it = ck.state_dict.find(k);
    ASSERT_NE(it, ck.state_dict.end());
    EXPECT_EQ(it->second.dtype, w.dtype);
    EXPECT_EQ(it->second.shape, w.shape);
    EXPECT_TRUE(it->second.bytes == w.bytes);
  }
  // The hyper_parameters carry the decoder's head counts and the window, not the ViT's.
  EXPECT_EQ(ck.hints.dec_heads, 4);
  EXPECT_EQ(ck.hints.dec_dim_head, 32);
  EXPECT_EQ(ck.hints.num_frames, 8);
  EXPECT_FALSE(ck.hints.vit_heads.has_value());
}

TEST(Checkpoint, KeepFilterAndSharedStorages) {
  HAPTIC_REQUIRE_FIXTURE(path, "tiny.ckpt");
  CheckpointOptions o;
  o.keep = [](const std::string& k) { return !is_training_only_key(k); };
  Checkpoint ck = read_checkpoint(path, o);
  EXPECT_EQ(ck.state_dict.count("initialized"), 0u);
  EXPECT_EQ(ck.state_dict.count("backbone_bg.pos_embed"), 0u);
  EXPECT_EQ(ck.state_dict.count("backbone.pos_embed"), 1u);
  EXPECT_EQ(ck.skipped.size(), 145u - ck.state_dict.size());
  // backbone_bg.* shares backbone.*'s storages: the same values come out of both.
  Checkpoint all = read_checkpoint(path);
  for (const auto& [k, a] : all.state_dict) {
    if (k.rfind("backbone_bg.", 0) == 0)
      EXPECT_TRUE(a.bytes == all.state_dict.at("backbone." + k.substr(12)).bytes) << k;
  }
}

TEST(Checkpoint, DamagedArchivesAreClearErrors) {
  TempDir d;
  write_zip(d / "noprefix.ckpt", {{"data.pkl", {'.', '.'}}}, false);
  EXPECT_NE(error_of([&] { read_checkpoint(d / "noprefix.ckpt"); }).find("no top folder"),
            std::string::npos);
  write_zip(d / "nopkl.ckpt", {{"x/version", {'3'}}}, false);
  EXPECT_NE(error_of([&] { read_checkpoint(d / "nopkl.ckpt"); }).find("no 'x/data.pkl'"),
            std::string::npos);
  // torch.save({'state_dict': {'w': torch.arange(4.).view(2, 2)}})'s data.pkl.
  const char* hex =
      "80027d7100580a00000073746174655f6469637471017d7102580100000077710363746f7263682e5f7574696c"
      "730a5f72656275696c645f74656e736f725f76320a71042828580700000073746f72616765710563746f726368"
      "0a466c6f617453746f726167650a71065801000000307107580300000063707571084b04747109514b004b024b"
      "0286710a4b024b0186710b8963636f6c6c656374696f6e730a4f726465726564446963740a710c2952710d7471"
      "0e52710f73732e";
  std::vector<uint8_t> pkl;
  for (size_t i = 0; hex[i]; i += 2) pkl.push_back(static_cast<uint8_t>(std::stoi(std::string(hex + i, 2), nullptr, 16)));
  std::vector<uint8_t> storage(16);
  for (int i = 0; i < 4; ++i) {
    float v = static_cast<float>(i);
    std::memcpy(storage.data() + 4 * i, &v, 4);
  }
  write_zip(d / "ok.ckpt", {{"x/data.pkl", pkl}, {"x/data/0", storage}}, false);
  EXPECT_EQ(read_checkpoint(d / "ok.ckpt").state_dict.at("w").to_f32(), (std::vector<float>{0, 1, 2, 3}));
  write_zip(d / "nostorage.ckpt", {{"x/data.pkl", pkl}}, false);
  EXPECT_NE(error_of([&] { read_checkpoint(d / "nostorage.ckpt"); }).find("storage 'x/data/0' (for 'w') is missing"),
            std::string::npos);
  write_zip(d / "short.ckpt", {{"x/data.pkl", pkl}, {"x/data/0", std::vector<uint8_t>(8)}}, false);
  EXPECT_NE(error_of([&] { read_checkpoint(d / "short.ckpt"); }).find("holds 8 bytes, its persistent id says 16"),
            std::string::npos);
  write_zip(d / "bigendian.ckpt", {{"x/data.pkl", pkl}, {"x/byteorder", {'b', 'i', 'g'}}, {"x/data/0", storage}}, false);
  EXPECT_NE(error_of([&] { read_checkpoint(d / "bigendian.ckpt"); }).find("big-endian"), std::string::npos);
  std::vector<uint8_t> cut(pkl.begin(), pkl.begin() + 60);
  write_zip(d / "cut.ckpt", {{"x/data.pkl", cut}, {"x/data/0", storage}}, false);
  EXPECT_NE(error_of([&] { read_checkpoint(d / "cut.ckpt"); }).find("x/data.pkl: truncated pickle"),
            std::string::npos);
  std::string e = error_of([&] { read_checkpoint(d / "absent.ckpt"); });
  EXPECT_NE(e.find("not found"), std::string::npos) << e;
  std::ofstream(d / "legacy.ckpt") << "\x80\x02\x8a\x0a";
  e = error_of([&] { read_checkpoint(d / "legacy.ckpt"); });
  EXPECT_NE(e.find("not a readable zip"), std::string::npos) << e;
}

TEST(Checkpoint, InferConfigFromTiny) {
  HAPTIC_REQUIRE_FIXTURE(path, "tiny.ckpt");
  const ArrayMap sd = read_checkpoint(path).state_dict;
  std::vector<std::string> notes;
  ModelConfig c = infer_config(sd, tiny_heads(), path, &notes);
  EXPECT_EQ(c.vit.embed_dim, 64);
  EXPECT_EQ(c.vit.depth, 2);
  EXPECT_EQ(c.vit.num_heads, 4);
  EXPECT_EQ(c.vit.mlp_dim, 256);
  EXPECT_EQ(c.vit.patch, 16);
  EXPECT_EQ(c.dec.dim, 128);
  EXPECT_EQ(c.dec.depth, 2);
  EXPECT_EQ(c.dec.heads, 4);
  EXPECT_EQ(c.dec.dim_head, 32);
  EXPECT_EQ(c.dec.mlp_dim, 256);
  EXPECT_EQ(c.dec.context_dim, 64);
  EXPECT_EQ(c.dec.pos_table_len, 30);
  EXPECT_EQ(c.dec.npose, 96);
  EXPECT_EQ(c.dec.nbetas, 10);
  EXPECT_EQ(c.dec.aux_dim, 1);
  EXPECT_EQ(c.dec.num_frames, 8);
  EXPECT_EQ(notes.size(), 1u);  // the window came from the default
  // Without hints the released defaults cannot be assumed at these widths.
  std::string e = error_of([&] { infer_config(sd, {}, path); });
  EXPECT_NE(e.find("'backbone.patch_embed.proj.weight'"), std::string::npos) << e;
  EXPECT_NE(e.find("--config"), std::string::npos) << e;
  ConfigHints vit_only;
  vit_only.vit_heads = 4;
  e = error_of([&] { infer_config(sd, vit_only, path); });
  EXPECT_NE(e.find("layers.0.1.fn.to_q.weight' has 128 rows"), std::string::npos) << e;
  // One decoder hint is enough: the other follows from the inner width.
  ConfigHints heads_only = vit_only;
  heads_only.dec_heads = 4;
  EXPECT_EQ(infer_config(sd, heads_only, path).dec.dim_head, 32);
  // A shape that contradicts the others names the key and both shapes.
  ArrayMap bad = sd;
  bad["mano_head.decshape.bias"] = Array::f32({11}, std::vector<float>(11));
  e = error_of([&] { infer_config(bad, tiny_heads(), path); });
  EXPECT_NE(e.find("'mano_head.decshape.bias' has shape (11,), the configuration needs (10,)"),
            std::string::npos) << e;
}

TEST(Weights, SaveLoadF32F16AndErrors) {
  HAPTIC_REQUIRE_FIXTURE(path, "tiny.ckpt");
  TempDir d;
  CheckpointOptions o;
  o.keep = [](const std::string& k) { return !is_training_only_key(k); };
  Weights w;
  w.tensors = read_checkpoint(path, o).state_dict;
  w.config = infer_config(w.tensors, tiny_heads(), path);
  save_weights(d / "w32.safetensors", w, DType::F32);
  save_weights(d / "w16.safetensors", w, DType::F16);
  Weights a = load_weights(d / "w32.safetensors");
  Weights h = load_weights(d / "w16.safetensors");
  EXPECT_EQ(config_to_string(a.config), config_to_string(w.config));
  EXPECT_EQ(a.tensors.size(), w.tensors.size());
  for (const auto& [k, t] : w.tensors) {
    SCOPED_TRACE(k);
    EXPECT_TRUE(a.get(k).bytes == t.bytes);
    const Array& x = h.get(k);
    const bool net_float = t.dtype == DType::F32 && k.rfind("mano.", 0) != 0;
    EXPECT_EQ(x.dtype, net_float ? DType::F16 : t.dtype);
    if (net_float) EXPECT_TRUE(x.bytes == t.cast(DType::F16).bytes);
    else EXPECT_TRUE(x.bytes == t.bytes);
  }
  EXPECT_EQ(a.f32("mano_head.init_cam").size(), 3u);
  EXPECT_NE(error_of([&] { a.get("nope"); }).find("missing tensor 'nope'"), std::string::npos);

  Safetensors st = read_safetensors(d / "w32.safetensors");
  auto with = [&](const std::function<void(Safetensors&)>& edit) {
    Safetensors s = st;
    edit(s);
    write_safetensors(d / "bad.safetensors", s.tensors, s.metadata);
    return error_of([&] { load_weights(d / "bad.safetensors"); });
  };
  std::string e = with([](Safetensors& s) { s.tensors.erase("backbone.last_norm.bias"); });
  EXPECT_NE(e.find("1 missing tensor(s): backbone.last_norm.bias"), std::string::npos) << e;
  e = with([](Safetensors& s) { s.tensors["backbone.blocks.0.norm1.weight"] = Array::f32({65}, std::vector<float>(65)); });
  EXPECT_NE(e.find("'backbone.blocks.0.norm1.weight' has shape (65,), the configuration needs (64,)"),
            std::string::npos) << e;
  e = with([](Safetensors& s) { s.tensors["backbone.blocks.7.norm1.weight"] = Array::f32({64}, std::vector<float>(64)); });
  EXPECT_NE(e.find("unexpected tensor(s) for this configuration: backbone.blocks.7.norm1.weight"),
            std::string::npos) << e;
  e = with([](Safetensors& s) { s.metadata.clear(); });
  EXPECT_NE(e.find("no 'haptic_config'"), std::string::npos) << e;
  e = with([](Safetensors& s) { s.tensors["mano_head.init_cam"] = Array::i64({1, 3}, {1, 2, 3}); });
  EXPECT_NE(e.find("'mano_head.init_cam' is int64, expected float32 or float16"), std::string::npos) << e;
}

TEST(Weights, ExpectedTensorsOfTheReleasedModel) {
  // keys_full.txt lists the released configuration's inference keys and shapes.
  HAPTIC_REQUIRE_FIXTURE(path, "keys_full.txt");
  std::ifstream f(path);
  std::map<std::string, std::string> listed;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    auto t1 = line.find('\t'), t2 = line.find('\t', t1 + 1);
    listed[line.substr(0, t1)] = line.substr(t1 + 1, t2 - t1 - 1);
  }
  ModelConfig c;  // the released defaults
  auto specs = expected_tensors(c);
  int64_t vit = 0, head = 0;
  for (const auto& s : specs) {
    SCOPED_TRACE(s.key);
    ASSERT_TRUE(listed.count(s.key));
    Array a;
    a.shape = s.shape;
    EXPECT_EQ(a.shape_str(), listed.at(s.key));
    (s.key.rfind("backbone.", 0) == 0 ? vit : head) += a.numel();
  }
  size_t inference_keys = 0;
  for (const auto& [k, shape] : listed)
    if ((k.rfind("backbone.", 0) == 0 || k.rfind("mano_head.", 0) == 0) &&
        k != "mano_head.transformer.pos_enc_f.pos_table" &&
        k != "mano_head.transformer.to_token_embedding.weight")
      ++inference_keys;
  EXPECT_EQ(specs.size(), inference_keys);
  EXPECT_EQ(vit, 630'912'000);  // keys_full.txt: backbone parameters
  // mano_head's 66,307,164 elements less the two unused tensors (30x64 + 1024).
  EXPECT_EQ(head, 66'307'164 - 30 * 64 - 1024);
}
