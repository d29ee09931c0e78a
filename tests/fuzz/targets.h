#pragma once
// The entry point of every parser the engine exposes to user files, one function per fuzz
// target. The libFuzzer programs (fuzz_<name>.cpp) and the ctest replay of the corpora and the
// regression inputs (tests/test_fuzz_regressions.cpp) call the same functions, so a finding
// that is fixed stays fixed. A parser may refuse any input with haptic::InputError; any other
// exception, a crash, a sanitizer report or an unbounded allocation is a finding.
#include "host/boxes_file.h"
#include "host/refine/keypoints_file.h"
#include "model/io/array.h"
#include "model/io/checkpoint.h"
#include "model/io/npz.h"
#include "model/io/pickle.h"
#include "model/io/safetensors.h"
#include "model/io/tflite.h"
#include "model/io/zip_archive.h"
#include "model/mano/mano_model.h"

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstdio>
#include <map>
#include <string>
#include <unordered_set>
#include <utility>
#include <vector>

#include <unistd.h>

namespace haptic::fuzz {

// Parsers that take a path (the zip readers go through libzip's file API) read the input from
// a per-process temporary.
class TempInput {
 public:
  TempInput(const uint8_t* data, size_t size, const char* ext) {
    const char* dir = std::getenv("TMPDIR");
    path_ = std::string(dir && *dir ? dir : "/tmp") + "/haptic_fuzz." + std::to_string(::getpid()) + ext;
    FILE* f = std::fopen(path_.c_str(), "wb");
    if (!f) std::abort();
    if (size && std::fwrite(data, 1, size, f) != size) std::abort();
    std::fclose(f);
  }
  ~TempInput() { ::unlink(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// Reads what a caller would read of a tree, so lazily wrong values (bad text, dangling
// pointers) show up too. Memo references make the tree a DAG: each value is visited once.
inline size_t walk(const pickle::Value* root) {
  std::unordered_set<const pickle::Value*> seen;
  std::vector<const pickle::Value*> todo{root};
  size_t n = 0;
  while (!todo.empty()) {
    const pickle::Value* v = todo.back();
    todo.pop_back();
    if (!v || !seen.insert(v).second) continue;
    n += v->describe().size();
    if (v->is_str()) n += v->text().size();
    if (v->is_dict_like()) n += v->get("state_dict") != nullptr;
    for (const auto* x : v->items) todo.push_back(x);
    for (const auto& [k, x] : v->entries) todo.push_back(k), todo.push_back(x);
    for (const auto* x : {v->args, v->kwargs, v->state}) todo.push_back(x);
  }
  return n;
}

template <class F>
void refuse_ok(F&& f) {
  try {
    f();
  } catch (const InputError&) {
  }
}

inline void safetensors(const uint8_t* d, size_t n) {
  refuse_ok([&] {
    Safetensors st = read_safetensors_bytes(d, n, "fuzz.safetensors");
    for (const auto& [k, a] : st.tensors)
      if (a.bytes.size() != size_t(a.numel()) * dtype_size(a.dtype)) std::abort();
  });
}

inline void npy(const uint8_t* d, size_t n) {
  refuse_ok([&] {
    Array a = read_npy_bytes(d, n, "fuzz.npy");
    if (a.bytes.size() != size_t(a.numel()) * dtype_size(a.dtype)) std::abort();
    (void)a.to_f64();
  });
}

inline void npz(const uint8_t* d, size_t n) {
  TempInput in(d, n, ".npz");
  refuse_ok([&] { (void)read_npz(in.path()); });
  refuse_ok([&] { (void)read_npz_strings(in.path()); });
}

inline void pickle_tree(const uint8_t* d, size_t n) {
  pickle::Policy p;
  p.allow = [](const std::string& m, const std::string&) { return m != "os"; };
  p.allow_persistent_ids = true;
  p.limits.max_values = 1'000'000;
  refuse_ok([&] {
    pickle::Tree t = pickle::unpickle(d, n, p, "fuzz.pkl");
    (void)walk(t.root());
  });
}

inline void checkpoint(const uint8_t* d, size_t n) {
  TempInput in(d, n, ".ckpt");
  refuse_ok([&] { (void)read_checkpoint(in.path()); });
}

// The input is the checkpoint's data.pkl, in a well-formed zip beside two storages (64 and
// 256 bytes, keys '0' and '1'), so the fuzzer spends its time in the tensor rebuilding rather
// than in the zip container.
inline void checkpoint_pickle(const uint8_t* d, size_t n) {
  TempInput in(nullptr, 0, ".ckpt");
  std::vector<std::pair<std::string, std::vector<uint8_t>>> members;
  members.emplace_back("archive/data.pkl", std::vector<uint8_t>(d, d + n));
  members.emplace_back("archive/byteorder", std::vector<uint8_t>{'l', 'i', 't', 't', 'l', 'e'});
  members.emplace_back("archive/data/0", std::vector<uint8_t>(64, 0x3c));
  members.emplace_back("archive/data/1", std::vector<uint8_t>(256, 0x3f));
  write_zip(in.path(), members, false);
  refuse_ok([&] {
    Checkpoint c = read_checkpoint(in.path());
    for (const auto& [k, a] : c.state_dict)
      if (a.bytes.size() != size_t(a.numel()) * dtype_size(a.dtype)) std::abort();
  });
}

inline void mano_pkl(const uint8_t* d, size_t n) {
  refuse_ok([&] { (void)load_mano_pkl_bytes(d, n, "fuzz_mano.pkl"); });
}

inline void mano(const uint8_t* d, size_t n) {
  TempInput in(d, n, ".mano");
  refuse_ok([&] {
    ManoModel m = load_mano(in.path());
    (void)m.to_arrays();
  });
}

// The check against a video of as many frames as the longest track (a real video bounds the
// frames itself; the fuzzer's tracks x frames is kept small).
inline void boxes(BoxesFile b) {
  size_t frames = 1;
  for (const auto& t : b.tracks)
    frames = std::max(frames, t.csv_rows.empty() ? t.boxes.size() : size_t(t.csv_rows.back().frame) + 1);
  if (frames * b.tracks.size() > (size_t{1} << 20)) return;
  check_boxes_against_video(b, int64_t(frames), 640, 480, "fuzz.boxes");
}

inline void boxes_json(const uint8_t* d, size_t n) {
  refuse_ok([&] { boxes(parse_boxes_json(std::string(reinterpret_cast<const char*>(d), n), "fuzz.json")); });
}

inline void boxes_csv(const uint8_t* d, size_t n) {
  refuse_ok([&] { boxes(parse_boxes_csv(std::string(reinterpret_cast<const char*>(d), n), "fuzz.csv")); });
}

// Keypoints are checked against a run whose tracks are those of the file, each as long as the
// file says, so the fuzzer reaches the per-frame checks as well as the parse.
inline void keypoints_json(const uint8_t* d, size_t n) {
  refuse_ok([&] {
    const std::string path = "fuzz_keypoints.json";
    refine::KeypointsFile kp = refine::parse_keypoints_json(std::string(reinterpret_cast<const char*>(d), n), path, 21);
    std::map<std::string, int> run;
    for (const auto& [id, t] : kp.tracks) {
      if (t.xyc.size() != size_t(t.frames) * size_t(t.K) * 3 || t.present.size() != size_t(t.frames)) std::abort();
      run[id] = t.frames;
    }
    refine::check_keypoints_against_run(kp, run, path);
  });
}

// A model read whole is walked as the graph executors walk it: every operator's tensors and
// every constant's values.
inline void tflite_model(const uint8_t* d, size_t n) {
  refuse_ok([&] {
    tflite::Model m = tflite::parse_tflite(d, n, "fuzz.tflite");
    size_t sum = 0;
    for (const auto& o : m.ops)
      for (int t : o.inputs)
        if (t >= 0) {
          const auto& x = m.tensor(t);
          if (x.kind == tflite::Tensor::Kind::ConstF16 || x.kind == tflite::Tensor::Kind::ConstF32)
            sum += x.values_f32().size();
          if (x.kind == tflite::Tensor::Kind::ConstI32 && int64_t(x.i32.size()) != x.numel())
            std::abort();
        }
    (void)sum;
  });
}

struct Target {
  const char* name;
  void (*run)(const uint8_t*, size_t);
};

inline const std::vector<Target>& targets() {
  static const std::vector<Target> t = {
      {"safetensors", safetensors}, {"npy", npy},
      {"npz", npz},                 {"pickle", pickle_tree},
      {"checkpoint", checkpoint},   {"checkpoint_pickle", checkpoint_pickle},
      {"mano_pkl", mano_pkl},       {"mano", mano},
      {"boxes_json", boxes_json},   {"boxes_csv", boxes_csv},
      {"keypoints_json", keypoints_json}, {"tflite", tflite_model}};
  return t;
}

}  // namespace haptic::fuzz
