// The pieces of issue 15 (the program as a new user meets it) below the command line: the
// backend choice, nearest-name suggestions, intrinsics checks, the incremental uplift the
// streamed overlay uses, the run folder as one unit, and damaged image folders.
#include "engine/context.h"
#include "host/backend_choice.h"
#include "host/nearest_name.h"
#include "host/run_folder.h"
#include "host/trajectory.h"
#include "host/video_source.h"
#include "model/io/array.h"
#include "tests/testutil.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>
#include <random>

#include <sys/stat.h>
#include <unistd.h>

namespace fs = std::filesystem;
using namespace haptic;

namespace {

void write_text(const std::string& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

}  // namespace

TEST(BackendChoice, ExplicitChoicesAreKept) {
  EXPECT_EQ(choose_backend("cpu", -1).backend, "cpu");
  EXPECT_EQ(choose_backend("vulkan", -1).backend, "vulkan");
  EXPECT_NE(test::error_of([] { choose_backend("gpu", -1); }).find("auto, vulkan or cpu"), std::string::npos);
}

// auto: the CPU path exactly when every Vulkan device is a CPU implementation (or there is none).
TEST(BackendChoice, AutoFollowsTheDeviceTypes) {
  if (std::getenv("HAPTIC_VK_DEVICE")) GTEST_SKIP() << "HAPTIC_VK_DEVICE picks the device";
  std::vector<hvk::DeviceInfo> devs;
  try {
    devs = hvk::Context::list_devices();
  } catch (const std::exception&) {
  }
  bool gpu = false;
  for (const auto& d : devs) gpu = gpu || d.type == "discrete" || d.type == "integrated" || d.type == "virtual";
  const BackendChoice c = choose_backend("auto", -1);
  EXPECT_EQ(c.backend, gpu ? "vulkan" : "cpu") << c.why;
  EXPECT_NE(c.why.find("auto"), std::string::npos);
  if (!devs.empty() && !gpu) {
    EXPECT_NE(c.why.find("CPU device"), std::string::npos) << c.why;
  }
  if (!devs.empty()) {
    EXPECT_EQ(choose_backend("auto", 0).backend, "vulkan");  // --device: the user's pick
  }
}

TEST(NearestName, FindsCloseNamesOnly) {
  const std::vector<std::string> cmds = {"run", "batch", "demo", "devices", "refine", "eval"};
  EXPECT_EQ(nearest_name("runn", cmds), "run");
  EXPECT_EQ(nearest_name("bacth", cmds), "batch");  // a swap of neighbours is one edit
  EXPECT_EQ(nearest_name("DEMO", cmds), "demo");
  EXPECT_EQ(nearest_name("xyzzyq", cmds), "");
  const std::vector<std::string> opts = {"--video", "--boxes", "--weights", "--out"};
  EXPECT_EQ(nearest_name("--vidoe", opts), "--video");
  EXPECT_EQ(nearest_name("--vid", opts), "--video");  // a prefix
  // A prefix is no closer than a name one edit away, in either order.
  EXPECT_EQ(nearest_name("camera_pose", {"camera_poses", "camera_poses_format"}), "camera_poses");
  EXPECT_EQ(nearest_name("camera_pose", {"camera_poses_format", "camera_poses"}), "camera_poses");
  EXPECT_EQ(nearest_name("intrinsic", {"tracks", "intrinsics"}), "intrinsics");
  const std::string m = unknown_name_message("key", "intrinsic", {"tracks", "intrinsics"});
  EXPECT_NE(m.find("did you mean \"intrinsics\""), std::string::npos) << m;
  EXPECT_NE(m.find("known: tracks, intrinsics"), std::string::npos) << m;
}

TEST(Intrinsics, FlagsMustBeFiniteAndFocalLengthsPositive) {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const auto err = [](IntrinsicsFlags k) { return test::error_of([&] { check_intrinsics_flags(k, "--"); }); };
  EXPECT_NE(err({0.f, {}, {}, {}}).find("--fx 0: expected a finite focal length > 0"), std::string::npos);
  EXPECT_NE(err({-100.f, {}, {}, {}}).find("--fx -100"), std::string::npos);
  EXPECT_NE(err({nan, {}, {}, {}}).find("--fx nan"), std::string::npos);
  EXPECT_NE(err({{}, inf, {}, {}}).find("--fy inf"), std::string::npos);
  EXPECT_NE(err({{}, {}, nan, {}}).find("--cx nan: expected a finite principal point"), std::string::npos);
  EXPECT_NE(err({{}, {}, {}, -inf}).find("--cy -inf"), std::string::npos);
  EXPECT_EQ(err({500.f, 500.f, -20.f, 0.f}), "<no InputError>");  // a principal point may be anywhere
}

// The overlay is drawn while the network runs from an uplift computed one window at a time:
// it must give exactly (bit for bit) what uplift() gives over all windows.
TEST(Uplift, ChainOneWindowAtATimeEqualsTheWhole) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<UpliftWindow> ws(5);
  for (auto& w : ws) {
    w.box_size = 100 + 20 * u(rng);
    for (int s = 0; s < 8; ++s)
      w.slots.push_back({1.f + 0.2f * u(rng), 0.1f * u(rng), 0.1f * u(rng), 5 + u(rng), 320 + 50 * u(rng), 240 + 50 * u(rng)});
  }
  for (Uplift mode : {Uplift::Haptic, Uplift::Weak2Full})
    for (bool left : {false, true}) {
      const CameraSetup cam{640, 480, default_intrinsics(640, 480), left};
      const auto all = uplift(ws, mode, cam);
      UpliftChain chain(mode, cam);
      for (size_t k = 0; k < ws.size(); ++k) {
        const auto one = chain.next(ws[k]);
        ASSERT_EQ(one.size(), all[k].size());
        for (size_t s = 0; s < one.size(); ++s)
          for (int i = 0; i < 3; ++i) EXPECT_EQ(one[s][i], all[k][s][i]) << k << " " << s;
      }
    }
}

TEST(RunFolder, ChecksTheOutputBeforeAnyWork) {
  test::TempDir tmp;
  const auto err = [](const std::string& out, bool force = false) {
    return test::error_of([&] { RunOutputFolder f(out, force); });
  };
  EXPECT_NE(err("").find("--out: empty path"), std::string::npos);
  write_text(tmp / "file", "x");
  EXPECT_NE(err(tmp / "file").find("exists and is not a folder"), std::string::npos);
  const std::string proc = err("/proc/haptic_no_such/out");
  EXPECT_NE(proc.find("/proc/haptic_no_such"), std::string::npos) << proc;
  EXPECT_NE(proc.find("("), std::string::npos) << proc;  // the system's reason
  // A folder that holds something else is refused unless forced.
  fs::create_directories(tmp / "theirs");
  write_text(tmp / "theirs/notes.txt", "mine");
  EXPECT_NE(err(tmp / "theirs").find("--force"), std::string::npos);
  EXPECT_EQ(err(tmp / "theirs", true), "<no InputError>");
  // A folder the process may not write into (root may write anywhere: then nothing to check).
  fs::create_directories(tmp / "ro");
  ::chmod((tmp / "ro").c_str(), 0555);
  if (::geteuid() != 0) {
    EXPECT_NE(err(tmp / "ro/out").find("Permission denied"), std::string::npos);
  }
  ::chmod((tmp / "ro").c_str(), 0755);
}

TEST(RunFolder, CommitsAsOneUnitAndCleansStaleStaging) {
  test::TempDir tmp;
  const std::string out = tmp / "out";
  {
    RunOutputFolder f(out, false);
    write_text(f.staging() + "/summary.json", R"({"frames": 3, "tracks": []})");
    write_text(f.staging() + "/left.npz", "old left");
    f.commit();
  }
  ASSERT_TRUE(fs::exists(out + "/left.npz"));
  // A staging folder of a process that is gone is removed; a run that fails leaves nothing.
  const std::string stale = tmp / ".out.partial.999999999";
  fs::create_directories(stale);
  write_text(stale + "/x", "x");
  {
    RunOutputFolder f(out, false);  // an earlier run's folder: no --force needed
    EXPECT_FALSE(fs::exists(stale));
    write_text(f.staging() + "/right.npz", "half");
  }  // not committed
  EXPECT_TRUE(fs::exists(out + "/left.npz"));
  EXPECT_FALSE(fs::exists(out + "/right.npz"));
  {
    RunOutputFolder f(out, false);
    write_text(f.staging() + "/summary.json", R"({"frames": 3, "tracks": []})");
    write_text(f.staging() + "/right.npz", "new right");
    f.commit();
  }
  // The new run replaced the old one whole: no stale left.npz beside the new right.npz.
  EXPECT_FALSE(fs::exists(out + "/left.npz"));
  EXPECT_TRUE(fs::exists(out + "/right.npz"));
  for (const auto& e : fs::directory_iterator(tmp.p))
    EXPECT_EQ(e.path().filename().string().find(".partial."), std::string::npos) << e.path();
}

// A JPEG cut short decodes in libjpeg to a grey-bottomed image with only a warning: the folder
// reader names the file and stops, or with skip_bad_images lists the frame as bad.
TEST(VideoSourceFolder, TruncatedJpegIsNamed) {
  test::TempDir tmp;
  fs::create_directories(tmp / "frames");
  cv::Mat img(48, 64, CV_8UC3, cv::Scalar(30, 120, 200));
  for (int i = 0; i < 4; ++i) cv::imwrite(tmp / ("frames/" + std::to_string(i) + ".jpg"), img);
  const std::string bad = tmp / "frames/2.jpg";
  const auto size = fs::file_size(bad);
  fs::resize_file(bad, size * 2 / 3);
  {
    VideoSource v(tmp / "frames");
    cv::Mat rgb;
    EXPECT_TRUE(v.next(rgb));
    EXPECT_TRUE(v.next(rgb));
    const std::string e = test::error_of([&] { v.next(rgb); });
    EXPECT_NE(e.find("2.jpg"), std::string::npos) << e;
    EXPECT_NE(e.find("cut short"), std::string::npos) << e;
    EXPECT_NE(e.find("frame 2"), std::string::npos) << e;
  }
  VideoSource v(tmp / "frames", true);
  cv::Mat rgb;
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(v.next(rgb)) << i;
  ASSERT_EQ(v.bad_frames().size(), 1u);
  EXPECT_EQ(v.bad_frames()[0].first, 2);
  EXPECT_TRUE(v.is_bad(2));
  EXPECT_FALSE(v.is_bad(1));
  EXPECT_EQ(v.declared_frames(), 4);
}

// A folder whose images differ in size: the error names the file to fix and the image whose
// size the folder took, not just a frame number.
TEST(VideoSourceFolder, MixedSizesNameTheFile) {
  test::TempDir tmp;
  fs::create_directories(tmp / "frames");
  for (int i = 0; i < 3; ++i)
    cv::imwrite(tmp / ("frames/f" + std::to_string(i) + ".png"),
                cv::Mat(i == 2 ? 40 : 48, 64, CV_8UC3, cv::Scalar(30, 120, 200)));
  VideoSource v(tmp / "frames");
  cv::Mat rgb;
  EXPECT_TRUE(v.next(rgb));
  EXPECT_TRUE(v.next(rgb));
  const std::string e = test::error_of([&] { v.next(rgb); });
  EXPECT_EQ(e.rfind(tmp / "frames/f2.png", 0), 0u) << e;  // the line starts with the file
  EXPECT_NE(e.find("64x40"), std::string::npos) << e;
  EXPECT_NE(e.find("f0.png"), std::string::npos) << e;
}
