// safetensors: round trip of every dtype and the metadata, F16 values, and the bounds checks a
// damaged or hostile header must fail.
#include "model/io/safetensors.h"
#include "tests/testutil.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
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



Array raw(DType t, std::vector<int64_t> shape) {
  Array a;
  a.dtype = t;
  a.shape = std::move(shape);
  a.bytes.resize(static_cast<size_t>(a.numel()) * dtype_size(t));
  for (size_t i = 0; i < a.bytes.size(); ++i) a.bytes[i] = static_cast<uint8_t>(i * 37 + 11);
  return a;
}

// A file with the given header text and data section, as a hostile writer might make it.
void write_raw(const std::string& path, const std::string& header, size_t data_bytes,
               uint64_t claimed_len = UINT64_MAX) {
  std::ofstream f(path, std::ios::binary);
  uint64_t n = claimed_len == UINT64_MAX ? header.size() : claimed_len;
  f.write(reinterpret_cast<const char*>(&n), 8);
  f << header;
  std::string data(data_bytes, '\x01');
  f << data;
}

}  // namespace

TEST(Safetensors, RoundTripEveryDtypeAndMetadata) {
  TempDir d;
  ArrayMap m;
  m["a.f32"] = Array::f32({2, 3}, test::random_floats(6, 1));
  m["b.f16"] = Array::f32({5}, {1.f, -2.f, 0.333f, 65504.f, 1e-7f}).cast(DType::F16);
  m["c.bf16"] = raw(DType::BF16, {3, 1});
  m["d.f64"] = Array::f64({2}, {1.0 / 3.0, -1e300});
  m["e.i64"] = Array::i64({3}, {INT64_MIN, 0, 42});
  m["f.i32"] = raw(DType::I32, {2, 2});
  m["g.i16"] = raw(DType::I16, {3});
  m["h.i8"] = raw(DType::I8, {7});
  m["i.u8"] = raw(DType::U8, {1, 1, 5});
  m["j.bool"] = Array::boolean({3}, {true, false, true});
  m["k.u32"] = raw(DType::U32, {2});
  m["l.scalar"] = Array::f32({}, {2.5f});
  m["m.empty"] = Array::f32({0, 4}, {});
  std::map<std::string, std::string> meta = {{"haptic_config", "{\"x\": 1}"}, {"format", "pt"}};
  write_safetensors(d / "w.safetensors", m, meta);
  Safetensors s = read_safetensors(d / "w.safetensors");
  EXPECT_EQ(s.metadata, meta);
  ASSERT_EQ(s.tensors.size(), m.size());
  for (const auto& [k, a] : m) {
    SCOPED_TRACE(k);
    const Array& b = s.tensors.at(k);
    EXPECT_EQ(a.dtype, b.dtype);
    EXPECT_EQ(a.shape, b.shape);
    EXPECT_EQ(a.bytes, b.bytes);
  }
  // The header is padded so the data section starts 8-byte aligned, with no temporary left.
  std::ifstream f(d / "w.safetensors", std::ios::binary);
  uint64_t n = 0;
  f.read(reinterpret_cast<char*>(&n), 8);
  EXPECT_EQ(n % 8, 0u);
  int entries = 0;
  for (auto& e : fs::directory_iterator(d.p)) { (void)e; ++entries; }
  EXPECT_EQ(entries, 1);
}

TEST(Safetensors, HeaderNamesDtypesAsTheFormatDoes) {
  TempDir d;
  ArrayMap m;
  m["w"] = Array::f32({2, 2}, {1, 2, 3, 4}).cast(DType::F16);
  m["z"] = Array::boolean({1}, {true});
  write_safetensors(d / "h.safetensors", m, {});
  std::ifstream f(d / "h.safetensors", std::ios::binary);
  uint64_t n = 0;
  f.read(reinterpret_cast<char*>(&n), 8);
  std::string h(n, '\0');
  f.read(h.data(), static_cast<std::streamsize>(n));
  auto j = nlohmann::json::parse(h);
  EXPECT_EQ(j["w"]["dtype"], "F16");
  EXPECT_EQ(j["w"]["shape"], nlohmann::json::array({2, 2}));
  EXPECT_EQ(j["w"]["data_offsets"], nlohmann::json::array({0, 8}));
  EXPECT_EQ(j["z"]["dtype"], "BOOL");
  EXPECT_EQ(j["z"]["data_offsets"], nlohmann::json::array({8, 9}));
  EXPECT_FALSE(j.contains("__metadata__"));
}

TEST(Safetensors, F16ValuesRoundToNearestEven) {
  TempDir d;
  std::vector<float> v = {1.f, 1.f + 1.f / 2048, 1.f + 3.f / 2048, -0.1f, 70000.f, 3e-8f};
  write_safetensors(d / "f.safetensors", {{"x", Array::f32({6}, v).cast(DType::F16)}}, {});
  auto back = read_safetensors(d / "f.safetensors").tensors.at("x").to_f32();
  // 1+1/2048 lies halfway between 1 and 1+1/1024 and goes to the even one (1); 1+3/2048 to
  // 1+2/1024; 70000 overflows to inf; 3e-8 is just above half the smallest subnormal 2^-24.
  EXPECT_EQ(back[0], 1.f);
  EXPECT_EQ(back[1], 1.f);
  EXPECT_EQ(back[2], 1.f + 2.f / 1024);
  EXPECT_NEAR(back[3], -0.1f, 0.1f / 1024);
  EXPECT_TRUE(std::isinf(back[4]));
  EXPECT_EQ(back[5], std::ldexp(1.f, -24));
}

TEST(Safetensors, HeaderBoundsAreChecked) {
  TempDir d;
  auto err = [&](const std::string& header, size_t data, uint64_t claimed = UINT64_MAX) {
    write_raw(d / "x.safetensors", header, data, claimed);
    return error_of([&] { read_safetensors(d / "x.safetensors"); });
  };
  auto has = [](const std::string& e, const std::string& what) {
    return e.find(what) != std::string::npos ? ::testing::AssertionSuccess()
                                             : ::testing::AssertionFailure() << e;
  };
  const std::string ok = R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})";
  EXPECT_EQ(err(ok, 8), "<no InputError>");
  EXPECT_TRUE(has(err(ok, 8, 1u << 20), "exceeds the file"));
  EXPECT_TRUE(has(err(ok, 8, 200'000'000), "100 MB"));
  EXPECT_TRUE(has(err(ok, 8, UINT64_MAX - 1), "exceeds the file"));
  EXPECT_TRUE(has(err(ok, 4), "lie outside the 4-byte data section"));
  EXPECT_TRUE(has(err("{not json", 0), "not valid JSON"));
  EXPECT_TRUE(has(err("[1,2]", 0), "not a JSON object"));
  EXPECT_TRUE(has(err(R"({"t":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", 8),
                  "span 8 bytes, but shape (3,) of F32 needs 12"));
  EXPECT_TRUE(has(err(R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[8,0]}})", 8),
                  "lie outside"));
  EXPECT_TRUE(has(err(R"({"t":{"dtype":"C64","shape":[1],"data_offsets":[0,8]}})", 8),
                  "unsupported dtype 'C64'"));
  EXPECT_TRUE(has(err(R"({"t":{"dtype":"F32","shape":[-1],"data_offsets":[0,4]}})", 4),
                  "non-negative"));
  EXPECT_TRUE(has(err(R"({"t":{"dtype":"F32","shape":[2]}})", 8), "'data_offsets'"));
  EXPECT_TRUE(has(err(R"({"t":{"dtype":"F32","shape":[4294967296,4294967296],"data_offsets":[0,8]}})", 8),
                  "implausibly large"));
  EXPECT_TRUE(has(err(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                      R"("b":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})", 8),
                  "overlap"));
  EXPECT_TRUE(has(err(R"({"__metadata__":{"k":1}})", 0), "must be a string"));
  std::ofstream(d / "short.safetensors") << "abc";
  EXPECT_TRUE(has(error_of([&] { read_safetensors(d / "short.safetensors"); }), "shorter"));
  EXPECT_TRUE(has(error_of([&] { read_safetensors(d / "absent.safetensors"); }), "cannot open"));
  // The error names the file.
  EXPECT_TRUE(has(err(ok, 4), d / "x.safetensors"));
}

TEST(Safetensors, TruncatedFileIsAnError) {
  TempDir d;
  write_safetensors(d / "t.safetensors", {{"x", Array::f32({100}, test::random_floats(100, 3))}}, {});
  fs::resize_file(d / "t.safetensors", fs::file_size(d / "t.safetensors") - 10);
  std::string e = error_of([&] { read_safetensors(d / "t.safetensors"); });
  EXPECT_NE(e.find("tensor 'x'"), std::string::npos) << e;
  EXPECT_NE(e.find("outside"), std::string::npos) << e;
}
