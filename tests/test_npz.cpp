// npy/npz reading and writing: every dtype, stored and deflated members, files written by numpy
// itself (through Debian's python3, when present), and the errors a damaged file must give.
#include "model/io/npz.h"
#include "tests/testutil.h"

#include <gtest/gtest.h>

#include <cstdio>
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

fs::path temp_dir() {
  fs::path d = fs::temp_directory_path() /
               ("haptic_test_npz_" + std::to_string(::getpid()) + "_" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::create_directories(d);
  return d;
}

Array raw(DType t, std::vector<int64_t> shape, const std::vector<uint8_t>& bytes) {
  Array a;
  a.dtype = t;
  a.shape = std::move(shape);
  a.bytes.assign(bytes.begin(), bytes.end());
  return a;
}

// One array per dtype, with values that would show a wrong element size or byte order.
ArrayMap every_dtype() {
  ArrayMap m;
  m["f32"] = Array::f32({2, 3}, {1.5f, -2.25f, 3e-8f, 1e30f, -0.f, 7.f});
  m["f64"] = Array::f64({3}, {1.0 / 3.0, -1e300, 5e-324});
  m["i64"] = Array::i64({2, 2}, {INT64_MIN, -1, 0, INT64_MAX});
  m["bool"] = Array::boolean({5}, {true, false, true, true, false});
  m["f16"] = Array::f32({4}, {1.f, -0.5f, 65504.f, 6.1035156e-05f}).cast(DType::F16);
  std::vector<uint8_t> b4;
  for (int32_t v : {-7, 123456789, 0, 42}) b4.insert(b4.end(), (uint8_t*)&v, (uint8_t*)&v + 4);
  m["i32"] = raw(DType::I32, {4}, b4);
  m["u32"] = raw(DType::U32, {2, 2}, b4);
  m["i16"] = raw(DType::I16, {2, 2, 1, 2}, b4);
  m["i8"] = raw(DType::I8, {16}, std::vector<uint8_t>(b4.begin(), b4.end()));
  m["u8"] = raw(DType::U8, {4, 4}, std::vector<uint8_t>(b4.begin(), b4.end()));
  m["scalar"] = Array::f32({}, {3.25f});
  m["empty"] = Array::f32({0, 5}, {});
  m["big"] = Array::f32({1000}, test::random_floats(1000, 7));
  return m;
}

void expect_same(const ArrayMap& a, const ArrayMap& b) {
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [k, v] : a) {
    SCOPED_TRACE(k);
    ASSERT_TRUE(b.count(k));
    const Array& w = b.at(k);
    EXPECT_EQ(v.dtype, w.dtype);
    EXPECT_EQ(v.shape, w.shape);
    EXPECT_EQ(v.bytes, w.bytes);
  }
}

std::vector<uint8_t> slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

void spit(const fs::path& p, const std::vector<uint8_t>& b, size_t n) {
  std::ofstream f(p, std::ios::binary);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(n));
}


bool have_numpy() {
  return std::system("/usr/bin/python3 -c 'import numpy' >/dev/null 2>&1") == 0;
}

}  // namespace

TEST(Npy, RoundTripEveryDtype) {
  for (const auto& [k, a] : every_dtype()) {
    SCOPED_TRACE(k);
    auto bytes = write_npy_bytes(a);
    // The data must start on a 64-byte boundary, as numpy writes it.
    EXPECT_EQ((bytes.size() - a.bytes.size()) % 64, 0u);
    Array b = read_npy_bytes(bytes.data(), bytes.size(), k);
    EXPECT_EQ(a.dtype, b.dtype);
    EXPECT_EQ(a.shape, b.shape);
    EXPECT_EQ(a.bytes, b.bytes);
  }
}

TEST(Npy, HeaderIsNumpyText) {
  auto bytes = write_npy_bytes(Array::f32({2, 3}, {1, 2, 3, 4, 5, 6}));
  std::string h(bytes.begin() + 10, bytes.end() - 24);
  EXPECT_EQ(h.rfind("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }", 0), 0u) << h;
  EXPECT_EQ(h.back(), '\n');
  auto one = write_npy_bytes(Array::f32({3}, {1, 2, 3}));
  EXPECT_NE(std::string(one.begin(), one.end()).find("'shape': (3,)"), std::string::npos);
}

TEST(Npy, FortranOrderAndBigEndianAreConverted) {
  // A (2,3) int16 array [[1,2,3],[4,5,6]] stored Fortran-ordered and big-endian.
  std::string header = "{'descr': '>i2', 'fortran_order': True, 'shape': (2, 3), }";
  header.append(128 - 10 - header.size() - 1, ' ');
  header += '\n';
  std::vector<uint8_t> b = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0,
                            static_cast<uint8_t>(header.size()), 0};
  b.insert(b.end(), header.begin(), header.end());
  for (int v : {1, 4, 2, 5, 3, 6}) { b.push_back(0); b.push_back(static_cast<uint8_t>(v)); }
  Array a = read_npy_bytes(b.data(), b.size(), "f.npy");
  EXPECT_EQ(a.shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(a.to_i64(), (std::vector<int64_t>{1, 2, 3, 4, 5, 6}));
}

// An empty array's other dims still make strides (fortran_to_c), so they are bounded too; a
// plausible empty array still reads. Found by the npy fuzzer.
TEST(Npy, EmptyArraysWithHugeOtherDimsAreRefused) {
  auto npy = [](const std::string& shape) {
    std::string header = "{'descr': '<i8', 'fortran_order': True, 'shape': " + shape + ", }";
    header.append(128 - 10 - header.size() - 1, ' ');
    header += '\n';
    std::vector<uint8_t> b = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0, static_cast<uint8_t>(header.size()), 0};
    b.insert(b.end(), header.begin(), header.end());
    return b;
  };
  auto huge = npy("(0, 666264, 6666626, 60, 26664)");
  EXPECT_NE(error_of([&] { read_npy_bytes(huge.data(), huge.size(), "e.npy"); }).find("e.npy: shape is implausibly large"),
            std::string::npos);
  auto fine = npy("(3, 0, 4)");
  Array a = read_npy_bytes(fine.data(), fine.size(), "e.npy");
  EXPECT_EQ(a.shape, (std::vector<int64_t>{3, 0, 4}));
  EXPECT_EQ(a.numel(), 0);
}

// Integers read from a float array (indices some files store as float64) must be whole numbers
// in range; NaN into int64 was undefined behaviour (mano fuzzer finding).
TEST(Array, FloatToIntegerNeedsWholeNumbers) {
  EXPECT_EQ(Array::f64({3}, {3.0, -1.0, 4294967295.0}).to_i64(), (std::vector<int64_t>{3, -1, 4294967295}));
  for (double bad : {std::nan(""), 2.5, 1e19, -1e300, HUGE_VAL})
    EXPECT_NE(error_of([&] { (void)Array::f64({1}, {bad}).to_i64(); }).find("where a whole number is expected"),
              std::string::npos) << bad;
  EXPECT_EQ(Array::f64({1}, {std::nan("")}).to_f32().size(), 1u);  // floats stay floats
}

TEST(Npy, BadHeadersAreClearErrors) {
  auto good = write_npy_bytes(Array::f32({2, 2}, {1, 2, 3, 4}));
  auto with_header = [&](std::string h) {
    h.append(118 - h.size(), ' ');
    h += '\n';
    std::vector<uint8_t> b(good.begin(), good.begin() + 8);
    b.push_back(static_cast<uint8_t>(h.size()));
    b.push_back(0);
    b.insert(b.end(), h.begin(), h.end());
    b.insert(b.end(), good.end() - 16, good.end());
    return b;
  };
  auto read = [](const std::vector<uint8_t>& b) {
    return error_of([&] { read_npy_bytes(b.data(), b.size(), "x.npz: member 'a.npy'"); });
  };
  std::vector<uint8_t> junk = {'P', 'K', 3, 4, 0, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_NE(read(junk).find("bad magic"), std::string::npos) << read(junk);
  EXPECT_NE(read(with_header("{'descr': '<c8', 'fortran_order': False, 'shape': (2,), }"))
                .find("unsupported dtype '<c8'"),
            std::string::npos);
  EXPECT_NE(read(with_header("{'descr': '|O', 'fortran_order': False, 'shape': (2,), }"))
                .find("unsupported dtype"),
            std::string::npos);
  EXPECT_NE(read(with_header("{'descr': '<f4', 'shape': (2, 2), }")).find("lacks"),
            std::string::npos);
  EXPECT_NE(read(with_header("{'descr': '<f4', 'fortran_order': False, 'shape': (2, x), }"))
                .find("bad .npy header"),
            std::string::npos);
  std::string wrong_size =
      read(with_header("{'descr': '<f4', 'fortran_order': False, 'shape': (3, 2), }"));
  EXPECT_NE(wrong_size.find("needs 24 bytes, 16 present (truncated)"), std::string::npos)
      << wrong_size;
  std::vector<uint8_t> short_header(good.begin(), good.begin() + 40);
  EXPECT_NE(read(short_header).find("truncated .npy header"), std::string::npos);
  std::vector<uint8_t> v9 = good;
  v9[6] = 9;
  EXPECT_NE(read(v9).find("version 9"), std::string::npos);
  EXPECT_EQ(read(with_header("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2), }")),
            "<no InputError>");
}

TEST(Npz, RoundTripStoredAndDeflated) {
  fs::path d = temp_dir();
  ArrayMap m = every_dtype();
  for (bool compress : {false, true}) {
    SCOPED_TRACE(compress);
    fs::path p = d / (compress ? "c.npz" : "s.npz");
    write_npz(p.string(), m, compress);
    expect_same(m, read_npz(p.string()));
    // No temporary is left beside the output.
    int files = 0;
    for (auto& e : fs::directory_iterator(d)) files += e.path().string().find(".tmp.") != std::string::npos;
    EXPECT_EQ(files, 0);
  }
  // The compressed file is smaller (the zeros of 'empty' and the header padding deflate).
  EXPECT_LT(fs::file_size(d / "c.npz"), fs::file_size(d / "s.npz"));
  fs::remove_all(d);
}

TEST(Npz, StringsRoundTrip) {
  fs::path d = temp_dir();
  write_npz((d / "s.npz").string(), {{"x", Array::f32({1}, {2.f})}}, false,
            {{"side", "right"}, {"empty", ""}, {"uni", "\u00e9\u4e2d\U0001f600"}});
  EXPECT_EQ(read_npz((d / "s.npz").string()).size(), 1u);
  auto s = read_npz_strings((d / "s.npz").string());
  EXPECT_EQ(s, (std::map<std::string, std::string>{
                   {"side", "right"}, {"empty", ""}, {"uni", "\u00e9\u4e2d\U0001f600"}}));
  fs::remove_all(d);
}

TEST(Npz, TruncatedAndMissingFilesAreClearErrors) {
  fs::path d = temp_dir();
  ArrayMap m = every_dtype();
  fs::path p = d / "a.npz";
  write_npz(p.string(), m, true);
  auto bytes = slurp(p);
  // Cut the archive: its central directory is gone.
  spit(d / "cut.npz", bytes, bytes.size() / 2);
  std::string e = error_of([&] { read_npz((d / "cut.npz").string()); });
  EXPECT_NE(e.find((d / "cut.npz").string()), std::string::npos) << e;
  EXPECT_NE(e.find("zip"), std::string::npos) << e;
  std::string nf = error_of([&] { read_npz((d / "nope.npz").string()); });
  EXPECT_NE(nf.find("not found"), std::string::npos) << nf;
  spit(d / "text.npz", std::vector<uint8_t>(100, 'a'), 100);
  EXPECT_NE(error_of([&] { read_npz((d / "text.npz").string()); }).find("not a readable zip"),
            std::string::npos);
  // Damage the deflated data of the first member in place (the directory stays intact).
  std::vector<uint8_t> hurt = bytes;
  for (size_t i = 80; i < 400 && i < hurt.size(); ++i) hurt[i] ^= 0x5a;
  spit(d / "hurt.npz", hurt, hurt.size());
  std::string h = error_of([&] { read_npz((d / "hurt.npz").string()); });
  EXPECT_NE(h.find("hurt.npz"), std::string::npos) << h;
  EXPECT_NE(h, "<no InputError>");
  fs::remove_all(d);
}

TEST(Npz, RequireChecksKeyShapeAndDtype) {
  ArrayMap m = every_dtype();
  EXPECT_NO_THROW(require(m, "f32", {2, -1}, "in.npz"));
  EXPECT_NO_THROW(require(m, "f32", DType::F32, {2, 3}, "in.npz"));
  EXPECT_EQ(error_of([&] { require(m, "nope", "in.npz"); }), "in.npz: missing array 'nope'");
  EXPECT_EQ(error_of([&] { require(m, "f32", {3, 2}, "in.npz"); }),
            "in.npz: array 'f32' has shape (2, 3), expected (3, 2) (-1 = any)");
  EXPECT_EQ(error_of([&] { require(m, "f64", DType::F32, {3}, "in.npz"); }),
            "in.npz: array 'f64' has dtype float64, expected float32");
}

TEST(NpzNumpy, ReadsWhatNumpyWrites) {
  if (!have_numpy()) GTEST_SKIP() << "/usr/bin/python3 with numpy not available";
  fs::path d = temp_dir();
  const std::string script =
      "import numpy as np, sys\n"
      "d = dict(f32=np.array([[1.5, -2.25, 3e-8], [1e30, -0.0, 7.0]], np.float32),\n"
      "  f64=np.array([1/3, -1e300, 5e-324]), i64=np.array([-2**63, -1, 0, 2**63-1]),\n"
      "  b=np.array([True, False, True]), f16=np.array([1, -0.5, 65504], np.float16),\n"
      "  u8=np.arange(6, dtype=np.uint8).reshape(2, 3), i32=np.array([-7, 123456789], np.int32),\n"
      "  scalar=np.float32(3.25), fortran=np.asfortranarray(np.arange(12.).reshape(3, 4)),\n"
      "  bigend=np.arange(5, dtype='>i4'), big=np.linspace(0, 1, 100000, dtype=np.float32),\n"
      "  text=np.array('h\\u00e9llo {\\\"a\\\": 1}'), raw=np.array(b'bytes'))\n"
      "np.savez(sys.argv[1] + '/stored.npz', **d)\n"
      "np.savez_compressed(sys.argv[1] + '/deflated.npz', **d)\n";
  std::ofstream(d / "gen.py") << script;
  ASSERT_EQ(std::system(("/usr/bin/python3 " + (d / "gen.py").string() + " " + d.string()).c_str()), 0);
  for (const char* name : {"stored.npz", "deflated.npz"}) {
    SCOPED_TRACE(name);
    ArrayMap m = read_npz((d / name).string());
    ASSERT_EQ(m.size(), 11u);
    EXPECT_EQ(m["f32"].dtype, DType::F32);
    EXPECT_EQ(m["f32"].shape, (std::vector<int64_t>{2, 3}));
    EXPECT_EQ(m["f32"].to_f32(), (std::vector<float>{1.5f, -2.25f, 3e-8f, 1e30f, -0.f, 7.f}));
    EXPECT_EQ(m["f64"].to_f64(), (std::vector<double>{1.0 / 3.0, -1e300, 5e-324}));
    EXPECT_EQ(m["i64"].to_i64(), (std::vector<int64_t>{INT64_MIN, -1, 0, INT64_MAX}));
    EXPECT_EQ(m["b"].dtype, DType::Bool);
    EXPECT_EQ(m["b"].to_i64(), (std::vector<int64_t>{1, 0, 1}));
    EXPECT_EQ(m["f16"].dtype, DType::F16);
    EXPECT_EQ(m["f16"].to_f32(), (std::vector<float>{1.f, -0.5f, 65504.f}));
    EXPECT_EQ(m["u8"].to_i64(), (std::vector<int64_t>{0, 1, 2, 3, 4, 5}));
    EXPECT_EQ(m["i32"].to_i64(), (std::vector<int64_t>{-7, 123456789}));
    EXPECT_TRUE(m["scalar"].shape.empty());
    EXPECT_EQ(m["scalar"].to_f32(), std::vector<float>{3.25f});
    std::vector<double> ramp(12);
    for (int i = 0; i < 12; ++i) ramp[i] = i;
    EXPECT_EQ(m["fortran"].to_f64(), ramp);
    EXPECT_EQ(m["bigend"].to_i64(), (std::vector<int64_t>{0, 1, 2, 3, 4}));
    auto big = m["big"].to_f32();
    ASSERT_EQ(big.size(), 100000u);
    EXPECT_EQ(big.front(), 0.f);
    EXPECT_EQ(big.back(), 1.f);
    auto text = read_npz_strings((d / name).string());
    EXPECT_EQ(text.size(), 2u);
    EXPECT_EQ(text["text"], "h\u00e9llo {\"a\": 1}");
    EXPECT_EQ(text["raw"], "bytes");
  }
  fs::remove_all(d);
}

TEST(NpzNumpy, NumpyReadsWhatWeWrite) {
  if (!have_numpy()) GTEST_SKIP() << "/usr/bin/python3 with numpy not available";
  fs::path d = temp_dir();
  ArrayMap m = every_dtype();
  write_npz((d / "ours.npz").string(), m, true, {{"side", "left"}, {"note", "caf\u00e9"}});
  // numpy recomputes a checksum of every value and the dtype names; we compare them here.
  const std::string script =
      "import numpy as np, sys\n"
      "z = np.load(sys.argv[1])\n"
      "assert z['side'] == 'left' and z['note'] == 'caf\\u00e9', (z['side'], z['note'])\n"
      "for k in sorted(z.files):\n"
      "    a = z[k]\n"
      "    if a.dtype.kind == 'U': continue\n"
      "    print(k, a.dtype.name, a.shape, a.tobytes().hex())\n";
  std::ofstream(d / "check.py") << script;
  std::string cmd = "/usr/bin/python3 " + (d / "check.py").string() + " " + (d / "ours.npz").string() +
                    " > " + (d / "out.txt").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream f(d / "out.txt");
  std::string line;
  size_t n = 0;
  while (std::getline(f, line)) {
    std::string key = line.substr(0, line.find(' '));
    SCOPED_TRACE(line);
    ASSERT_TRUE(m.count(key));
    const Array& a = m.at(key);
    std::string hex;
    char buf[3];
    for (uint8_t c : a.bytes) { std::snprintf(buf, 3, "%02x", c); hex += buf; }
    std::string shape = a.shape_str();
    std::string expected = key + " " + dtype_name(a.dtype) + " " + shape + " " + hex;
    EXPECT_EQ(line, expected);
    ++n;
  }
  EXPECT_EQ(n, m.size());
  fs::remove_all(d);
}

TEST(NpzFixture, ReadsTinyIo) {
  HAPTIC_REQUIRE_FIXTURE(path, "tiny_io.npz");
  ArrayMap m = read_npz(path);
  const Array& img = require(m, "img", DType::F32, {1, 8, 3, 256, 256}, path);
  EXPECT_EQ(img.bytes.size(), size_t{8} * 3 * 256 * 256 * 4);
  require(m, "feat_crop", DType::F32, {8, 64, 16, 12}, path);
  require(m, "token_out__f64", DType::F64, {8, 128}, path);
  // The fixture's description travels as a numpy text member.
  auto text = read_npz_strings(path);
  ASSERT_TRUE(text.count("meta_json"));
  EXPECT_EQ(text["meta_json"].front(), '{');
}
