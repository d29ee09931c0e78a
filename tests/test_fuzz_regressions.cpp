// Replays every seed of tests/fuzz/corpus/<target>/ and every input a fuzzer once crashed on
// (tests/fuzz/regressions/<target>/) through the same entry points as the libFuzzer targets
// (tests/fuzz/targets.h), in the normal build: each must be read or refused with an
// InputError, nothing else. The seeds must also still parse, so the corpus stays meaningful.
#include "tests/fuzz/targets.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

namespace fs = std::filesystem;

namespace {

fs::path fuzz_dir() {
  const char* src = std::getenv("HAPTIC_SOURCE");
  // CMake compiles with absolute paths, so this file's folder is the fallback.
  if (!src || !*src) return fs::path(__FILE__).parent_path() / "fuzz";
  return fs::path(src) / "tests" / "fuzz";
}

std::vector<uint8_t> slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::vector<fs::path> files_in(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().filename().string()[0] != '.') out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

// Seeds are valid files: parse them strictly (an InputError here means a seed rotted).
void parse_strictly(const std::string& target, const std::vector<uint8_t>& b) {
  const uint8_t* d = b.data();
  const size_t n = b.size();
  using namespace haptic;
  if (target == "safetensors") {
    (void)read_safetensors_bytes(d, n, "seed");
  } else if (target == "npy") {
    (void)read_npy_bytes(d, n, "seed");
  } else if (target == "npz") {
    fuzz::TempInput in(d, n, ".npz");
    EXPECT_FALSE(read_npz(in.path()).empty());
  } else if (target == "pickle") {
    pickle::Policy p;
    p.allow = [](const std::string&, const std::string&) { return true; };
    (void)pickle::unpickle(d, n, p, "seed");
  } else if (target == "checkpoint") {
    fuzz::TempInput in(d, n, ".ckpt");
    EXPECT_FALSE(read_checkpoint(in.path()).state_dict.empty());
  } else if (target == "mano_pkl") {
    (void)load_mano_pkl_bytes(d, n, "seed");
  } else if (target == "mano") {
    fuzz::TempInput in(d, n, ".mano");
    (void)load_mano(in.path());
  } else if (target == "boxes_json") {
    EXPECT_FALSE(parse_boxes_json(std::string(b.begin(), b.end()), "seed").tracks.empty());
  } else if (target == "boxes_csv") {
    EXPECT_FALSE(parse_boxes_csv(std::string(b.begin(), b.end()), "seed").tracks.empty());
  } else if (target == "keypoints_json") {
    EXPECT_FALSE(refine::parse_keypoints_json(std::string(b.begin(), b.end()), "seed", 21).tracks.empty());
  } else if (target == "tflite") {
    EXPECT_FALSE(tflite::parse_tflite(d, n, "seed").ops.empty());
  }
}

}  // namespace

TEST(FuzzRegressions, EveryTargetHasSeeds) {
  for (const auto& t : haptic::fuzz::targets())
    EXPECT_FALSE(files_in(fuzz_dir() / "corpus" / t.name).empty()) << t.name;
}

TEST(FuzzRegressions, SeedsParse) {
  for (const auto& t : haptic::fuzz::targets())
    for (const auto& f : files_in(fuzz_dir() / "corpus" / t.name)) {
      SCOPED_TRACE(f.string());
      if (f.filename().string().rfind("refused_", 0) == 0) continue;  // meant to be refused
      try {
        parse_strictly(t.name, slurp(f));
      } catch (const haptic::InputError& e) {
        ADD_FAILURE() << t.name << " seed " << f << " refused: " << e.what();
      }
    }
}

TEST(FuzzRegressions, CorpusAndFindingsReplay) {
  size_t replayed = 0;
  for (const auto& t : haptic::fuzz::targets())
    for (const char* kind : {"corpus", "regressions"})
      for (const auto& f : files_in(fuzz_dir() / kind / t.name)) {
        SCOPED_TRACE(f.string());
        std::vector<uint8_t> b = slurp(f);
        // Anything but InputError escapes and fails the test; a crash fails the program.
        EXPECT_NO_THROW(t.run(b.data(), b.size())) << t.name << " " << f;
        ++replayed;
      }
  EXPECT_GT(replayed, 20u);
}
