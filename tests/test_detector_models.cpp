// The detector model lookup: which folder wins (--detector-models > HAPTIC_MODELS > the user's
// cache), the errors for a missing, truncated or altered file (they must name the file and the
// fetch command), SHA-256 against published test vectors, the table against the Python tests'
// own copy (tests/py/detector_goldens.py), and the real models when they have been fetched.
#include "model/io/detector_models.h"
#include "model/io/sha256.h"
#include "tests/detector_goldens.h"
#include "tests/testutil.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>

namespace fs = std::filesystem;
using namespace haptic;
using haptic::test::error_of;

namespace {

// Sets or clears environment variables for one test and puts the old values back.
class EnvGuard {
 public:
  ~EnvGuard() {  // newest first, so a variable set twice gets its original value back
    for (auto it = saved_.rbegin(); it != saved_.rend(); ++it) {
      const auto& [name, old] = *it;
      if (old) ::setenv(name.c_str(), old->c_str(), 1);
      else ::unsetenv(name.c_str());
    }
  }
  void set(const std::string& name, const std::optional<std::string>& value) {
    const char* old = std::getenv(name.c_str());
    saved_.emplace_back(name, old ? std::optional<std::string>(old) : std::nullopt);
    if (value) ::setenv(name.c_str(), value->c_str(), 1);
    else ::unsetenv(name.c_str());
  }

 private:
  std::vector<std::pair<std::string, std::optional<std::string>>> saved_;
};

void write_file(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

const DetectorModelFile& entry(const std::string& name) {
  for (const DetectorModelFile& f : detector_model_files())
    if (f.name == name) return f;
  throw std::logic_error("no table entry " + name);
}

}  // namespace

TEST(Sha256, PublishedVectors) {
  // FIPS 180-2 examples (and the empty string), and a file long enough to cross the 1 MiB read
  // chunk, so a lost or repeated chunk changes the digest.
  EXPECT_EQ(sha256_hex("", 0), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc", 3), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  const std::string two_blocks = "abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq";
  EXPECT_EQ(sha256_hex(two_blocks.data(), two_blocks.size()),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  haptic::test::TempDir dir;
  write_file(dir / "million_a", std::string(1000000, 'a'));
  EXPECT_EQ(sha256_file_hex(dir / "million_a"),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  write_file(dir / "three_mib", std::string(3 << 20, 'a') + "b");
  std::string whole(3 << 20, 'a');
  whole += "b";
  EXPECT_EQ(sha256_file_hex(dir / "three_mib"), sha256_hex(whole.data(), whole.size()));
  EXPECT_NE(error_of([&] { sha256_file_hex(dir / "absent"); }).find("absent"), std::string::npos);
}

TEST(DetectorModels, FolderPrecedence) {
  EnvGuard env;
  env.set("HAPTIC_MODELS", "/env/models");
  env.set("XDG_CACHE_HOME", "/xdg");
  env.set("HOME", "/home/someone");
  EXPECT_EQ(detector_models_dir("/cli/models"), "/cli/models");
  EXPECT_EQ(detector_models_dir(), "/env/models");
  env.set("HAPTIC_MODELS", "");  // set but empty counts as unset
  EXPECT_EQ(detector_models_dir(), "/xdg/haptic-vk/models");
  env.set("XDG_CACHE_HOME", std::nullopt);
  EXPECT_EQ(detector_models_dir(), "/home/someone/.cache/haptic-vk/models");
  env.set("HOME", std::nullopt);
  EXPECT_NE(error_of([] { detector_models_dir(); }).find("--detector-models"), std::string::npos);
  EXPECT_EQ(detector_models_dir("/cli/models"), "/cli/models");
}

TEST(DetectorModels, BadFilesNameTheFileAndTheFetchCommand) {
  haptic::test::TempDir dir;
  EnvGuard env;
  env.set("HAPTIC_MODELS", std::nullopt);
  env.set("XDG_CACHE_HOME", std::nullopt);
  env.set("HOME", dir.p.string());
  const std::string cache = dir / ".cache/haptic-vk/models";
  const DetectorModelFile& lite = entry("hand_landmark_lite.tflite");

  // Missing, from the default cache: the plain fetch command.
  std::string e = error_of([] { detector_model_path("hand_landmark_lite.tflite"); });
  EXPECT_NE(e.find(cache + "/hand_landmark_lite.tflite"), std::string::npos) << e;
  EXPECT_NE(e.find("missing"), std::string::npos) << e;
  EXPECT_NE(e.find("run haptic models fetch to fetch"), std::string::npos) << e;

  // Wrong size, in an override folder: the command names that folder.
  write_file(dir / "hand_landmark_lite.tflite", "TFL3 truncated");
  e = error_of([&] { detector_model_path("hand_landmark_lite", dir.p.string()); });
  EXPECT_NE(e.find(dir / "hand_landmark_lite.tflite"), std::string::npos) << e;
  EXPECT_NE(e.find("14 bytes, expected " + std::to_string(lite.bytes)), std::string::npos) << e;
  EXPECT_NE(e.find("haptic models fetch --detector-models " + dir.p.string()), std::string::npos) << e;

  // Right size, altered content: the SHA-256 check must catch it.
  write_file(dir / "hand_landmark_lite.tflite", std::string(lite.bytes, '\0'));
  e = error_of([&] { detector_model_path("hand_landmark_lite.tflite", dir.p.string()); });
  EXPECT_NE(e.find("SHA-256"), std::string::npos) << e;
  EXPECT_NE(e.find(std::string("expected ") + lite.sha256), std::string::npos) << e;

  // HAPTIC_MODELS: the command carries it.
  env.set("HAPTIC_MODELS", dir.p.string());
  e = error_of([] { detector_model_path("palm_detection_full.tflite"); });
  EXPECT_NE(e.find("HAPTIC_MODELS=" + dir.p.string() + " haptic models fetch"), std::string::npos)
      << e;

  EXPECT_THROW(detector_model_path("palm_detection_huge.tflite"), std::invalid_argument);
}

TEST(DetectorModels, TableMatchesThePythonTestsCopy) {
  const char* src = std::getenv("HAPTIC_SOURCE");
  if (!src) GTEST_SKIP() << "HAPTIC_SOURCE not set (ctest sets it)";
  std::ifstream f(fs::path(src) / "tests/py/detector_goldens.py");
  ASSERT_TRUE(f) << "cannot read tests/py/detector_goldens.py";
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string text = ss.str();
  const std::regex row(R"re("(\w+)": \(([0-9]+), "([0-9a-f]{64})"\))re");
  size_t rows = 0;
  for (std::sregex_iterator it(text.begin(), text.end(), row), end; it != end; ++it, ++rows) {
    const DetectorModelFile& want = entry((*it)[1].str() + ".tflite");
    EXPECT_EQ(std::stoull((*it)[2].str()), want.bytes) << (*it)[1];
    EXPECT_EQ((*it)[3].str(), want.sha256) << (*it)[1];
  }
  EXPECT_EQ(rows, detector_model_files().size());
}

TEST(DetectorModels, FetchedModelsVerify) {
  const std::string dir = detector_models_dir();
  for (const DetectorModelFile& f : detector_model_files())
    if (!fs::exists(fs::path(dir) / f.name))
      GTEST_SKIP() << "models not fetched into " << dir << " (haptic models fetch)";
  for (const DetectorModelFile& f : detector_model_files())
    EXPECT_EQ(detector_model_path(f.name), (fs::path(dir) / f.name).string());
}

// The golden records other tests compare against load in C++ with the shapes the models have,
// one label per row, the real photos first and the synthetic patterns last.
TEST(DetectorGoldens, LoadInCpp) {
  for (const std::string model : {"palm_detection_full", "hand_landmark_full"}) {
    SCOPED_TRACE(model);
    HAPTIC_REQUIRE_DETECTOR_GOLDENS(g, model);
    const bool palm = model.starts_with("palm");
    const int64_t s = palm ? 192 : 224;
    const Array& x = require(g.arrays, "input", DType::F32, {-1, s, s, 3}, g.path);
    const int64_t n = x.shape[0];
    EXPECT_EQ(int64_t(g.labels.size()), n);
    EXPECT_TRUE(g.labels.front().starts_with("photo:hands.jpg")) << g.labels.front();
    EXPECT_EQ(g.labels.back(), "synthetic:zeros");
    if (palm) {
      require(g.arrays, "Identity", DType::F32, {n, 2016, 18}, g.path);
      require(g.arrays, "Identity_1", DType::F32, {n, 2016, 1}, g.path);
      require(g.arrays, "letterbox", DType::F32, {n, 4}, g.path);
    } else {
      for (const char* k : {"Identity", "Identity_3"}) require(g.arrays, k, DType::F32, {n, 63}, g.path);
      for (const char* k : {"Identity_1", "Identity_2"}) require(g.arrays, k, DType::F32, {n, 1}, g.path);
      require(g.arrays, "roi", DType::F32, {n, 5}, g.path);
    }
  }
}
