// haptic batch's pieces: the manifest (both spellings, names, errors that point at the line or
// field), shards that cover the manifest exactly once, the completion marker and the atomic
// commit of a video's folder, and the property the batching rests on: grouping clips of
// different videos into one network call gives every clip the bytes it gets alone.
#include "host/batch/batch_runner.h"
#include "host/batch/fitting_call.h"
#include "host/batch/instance_id.h"
#include "host/batch/manifest.h"
#include "host/batch/shard.h"
#include "host/batch/video_dir.h"
#include "host/batch/video_lock.h"
#include "host/demo_scene.h"
#include "host/run_pipeline.h"
#include "host/video_source.h"
#include "model/io/array.h"
#include "model/io/weights.h"
#include "engine/vk.h"
#include "tests/testutil.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>

#include <unistd.h>

namespace haptic {
namespace {

using haptic::test::error_of;

namespace fs = std::filesystem;


fs::path temp_dir(const std::string& what) {
  fs::path p = fs::temp_directory_path() / ("haptic_test_batch_" + what + "_" + std::to_string(getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

bool same_bytes(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

void write_file(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
}

TEST(BatchManifest, TextLinesNamesAndPaths) {
  const std::string text =
      "# videos of the day\n"
      "\n"
      "a.mp4 a.json\n"
      "  sub/a.mp4   sub/a.csv   # the same stem: a-2\n"
      "/abs/b.mp4 b.json named\n"
      "\"with space/c d.mp4\" c.json 1000 1001 320 240\n"
      "e.mp4 e.json a-2x 900 900 10.5 20\r\n"
      "frames/ f.json\n";
  auto m = parse_manifest(text, "m.txt", "/data");
  ASSERT_EQ(m.size(), 6u);
  EXPECT_EQ(m[0].video, "/data/a.mp4");
  EXPECT_EQ(m[0].boxes, "/data/a.json");
  EXPECT_EQ(m[0].name, "a");
  EXPECT_EQ(m[0].where, "m.txt:3");
  EXPECT_EQ(m[1].name, "a-2");
  EXPECT_EQ(m[1].boxes, "/data/sub/a.csv");
  EXPECT_EQ(m[2].video, "/abs/b.mp4");
  EXPECT_EQ(m[2].name, "named");
  EXPECT_EQ(m[3].video, "/data/with space/c d.mp4");
  EXPECT_EQ(m[3].name, "c d");
  ASSERT_TRUE(m[3].intrinsics.fx && m[3].intrinsics.cy);
  EXPECT_FLOAT_EQ(*m[3].intrinsics.fx, 1000.f);
  EXPECT_FLOAT_EQ(*m[3].intrinsics.fy, 1001.f);
  EXPECT_FLOAT_EQ(*m[3].intrinsics.cy, 240.f);
  EXPECT_EQ(m[4].name, "a-2x");
  EXPECT_FLOAT_EQ(*m[4].intrinsics.cx, 10.5f);
  EXPECT_EQ(m[5].name, "frames");
  for (int i = 0; i < 6; ++i) EXPECT_EQ(m[size_t(i)].index, i);
}

TEST(BatchManifest, ExplicitNamesAreReservedFirst) {
  // The second line's default name would be "x"; the third line claims it explicitly.
  auto m = parse_manifest("x.mp4 x.json x-2\nx.mp4 y.json\nz.mp4 z.json x\n", "m.txt", "");
  EXPECT_EQ(m[0].name, "x-2");
  EXPECT_EQ(m[1].name, "x-3");
  EXPECT_EQ(m[2].name, "x");
  std::set<std::string> names;
  for (const auto& e : m) names.insert(e.name);
  EXPECT_EQ(names.size(), m.size());
}

TEST(BatchManifest, Json) {
  const std::string text = R"([
    {"video": "v1.mp4", "boxes": "b1.json"},
    {"video": "v2.mp4", "boxes": "/b2.csv", "name": "two", "intrinsics": {"fx": 800, "cx": 100}}
  ])";
  auto m = parse_manifest(text, "m.json", "base");
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].video, "base/v1.mp4");
  EXPECT_EQ(m[0].name, "v1");
  EXPECT_EQ(m[1].boxes, "/b2.csv");
  EXPECT_EQ(m[1].name, "two");
  EXPECT_FLOAT_EQ(*m[1].intrinsics.fx, 800.f);
  EXPECT_FALSE(m[1].intrinsics.fy.has_value());
  EXPECT_FLOAT_EQ(*m[1].intrinsics.cx, 100.f);
  EXPECT_EQ(m[1].where, "m.json: [1]");
}

// A video without boxes (alone on its line, "-" for its boxes, no "boxes" key) is kept with
// empty boxes: the hand tracker finds them.
TEST(BatchManifest, BoxesMayBeLeftOut) {
  const auto m = parse_manifest("clip.mp4\nclip.mp4 - second\n", "m.txt", "/data");
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].video, "/data/clip.mp4");
  EXPECT_TRUE(m[0].boxes.empty());
  EXPECT_TRUE(m[1].boxes.empty());
  EXPECT_EQ(m[1].name, "second");
  const auto j = parse_manifest("[{\"video\": \"v.mp4\", \"name\": \"x\"}]", "m.json", "/data");
  ASSERT_EQ(j.size(), 1u);
  EXPECT_TRUE(j[0].boxes.empty());
}

TEST(BatchManifest, ErrorsNameTheLineAndField) {
  const auto text = [](const std::string& t) { return error_of([&] { parse_manifest(t, "m.txt", ""); }); };
  EXPECT_NE(text("a.mp4 a.json\na.mp4 a.json n 1\n").find("m.txt:2: expected `video [boxes|-]"), std::string::npos);
  EXPECT_NE(text("a.mp4 a.json n 1 2 3\n").find("m.txt:1: fx 'n' is not a number"), std::string::npos);  // 6 fields: no name
  EXPECT_NE(text("a.mp4 a.json 1 2 3\n").find("found 5"), std::string::npos);
  EXPECT_NE(text("a.mp4 a.json n 1e3 x 3 4\n").find("m.txt:1: fy 'x' is not a number"), std::string::npos);
  EXPECT_NE(text("a.mp4 a.json -5 5 3 4\n").find("fx -5: expected a finite focal length > 0"), std::string::npos);
  EXPECT_NE(text("\"a.mp4 a.json\n").find("m.txt:1: a quoted field has no closing"), std::string::npos);
  EXPECT_NE(text("a.mp4 a.json n\nb.mp4 b.json n\n").find("m.txt:2: name 'n' is already used at m.txt:1"),
            std::string::npos);
  EXPECT_NE(text("a.mp4 a.json .hidden\n").find("starts with '.'"), std::string::npos);
  EXPECT_NE(text("a.mp4 a.json x/y\n").find("cannot be an output folder"), std::string::npos);
  EXPECT_NE(text("a.mp4 a.json summary.json\n").find("batch report"), std::string::npos);
  EXPECT_NE(text("# nothing\n\n").find("m.txt: the manifest lists no videos"), std::string::npos);
  const auto json = [](const std::string& t) { return error_of([&] { parse_manifest(t, "m.json", ""); }); };
  EXPECT_NE(json("[{\"video\": \"a\", \"boxes\": \"b\"}, {\"boxes\": \"c\"}]").find("m.json: [1]: missing \"video\""),
            std::string::npos);
  EXPECT_NE(json("[{\"video\": \"a\", \"boxes\": \"\"}]").find("\"boxes\" must be a non-empty string"),
            std::string::npos);
  EXPECT_NE(json("[{\"video\": \"a\", \"boxes\": \"b\", \"nmae\": \"x\"}]").find("unknown field \"nmae\""),
            std::string::npos);
  EXPECT_NE(json("[{\"video\": 3, \"boxes\": \"b\"}]").find("\"video\" must be a non-empty string"), std::string::npos);
  EXPECT_NE(json("[{\"video\": \"a\", \"boxes\": \"b\", \"intrinsics\": {\"fx\": \"9\"}}]")
                .find("m.json: [0].intrinsics.fx: expected a number"),
            std::string::npos);
  EXPECT_NE(json("[{\"video\": \"a\", \"boxes\": \"b\"},]").find("m.json: not valid JSON"), std::string::npos);
  EXPECT_NE(json("[3]").find("m.json: [0]: expected an object"), std::string::npos);
  EXPECT_NE(error_of([] { read_manifest("/nonexistent/m.txt"); }).find("/nonexistent/m.txt: cannot read"),
            std::string::npos);
}

// The JSON-only camera fields: poses resolved like boxes, each value through `haptic run`'s own
// check, every mistake one error naming the entry and the field.
TEST(BatchManifest, CameraFields) {
  const std::string text = R"([
    {"video": "v1.mp4", "boxes": "b1.json", "camera_poses": "poses/v1.txt", "camera_poses_format": "tum",
     "camera_poses_match": "time", "camera_poses_t0": 0, "camera_poses_scale": 0.5},
    {"video": "v2.mp4", "camera_motion": "estimate"},
    {"video": "v3.mp4", "camera_motion": "none"},
    {"video": "v4.mp4", "camera_poses": "/abs/p.json"},
    {"video": "v5.mp4"}
  ])";
  const auto m = parse_manifest(text, "m.json", "base");
  ASSERT_EQ(m.size(), 5u);
  EXPECT_EQ(m[0].camera.poses, "base/poses/v1.txt");
  EXPECT_EQ(m[0].camera.format, "tum");
  EXPECT_EQ(m[0].camera.match, "time");
  ASSERT_TRUE(m[0].camera.t0.has_value());
  EXPECT_EQ(*m[0].camera.t0, 0.0);
  EXPECT_EQ(m[0].camera.scale, 0.5);
  EXPECT_FALSE(m[0].camera_motion_given);
  EXPECT_EQ(m[1].camera.motion, "estimate");
  EXPECT_TRUE(m[1].camera_motion_given);
  EXPECT_EQ(m[3].camera.poses, "/abs/p.json");
  EXPECT_EQ(m[3].camera.format, "auto");

  // The batch's --camera-motion reaches only entries that give neither poses nor a motion.
  BatchOptions o;
  o.camera_motion = "estimate";
  EXPECT_EQ(describe_camera(entry_camera(m[0], o)), "poses: base/poses/v1.txt");
  EXPECT_EQ(describe_camera(entry_camera(m[1], o)), "estimate");
  EXPECT_EQ(describe_camera(entry_camera(m[2], o)), "none");
  EXPECT_EQ(describe_camera(entry_camera(m[3], o)), "poses: /abs/p.json");
  EXPECT_EQ(describe_camera(entry_camera(m[4], o)), "estimate");
  o.camera_motion = "none";
  EXPECT_EQ(describe_camera(entry_camera(m[4], o)), "none");
  // Each entry's camera becomes the CameraInput `haptic run` makes of the same options.
  const RunOptions r0 = entry_options(m[0], o, "out");
  EXPECT_EQ(r0.camera.poses, "base/poses/v1.txt");
  EXPECT_EQ(r0.camera.file.format, PoseFormat::Tum);
  EXPECT_EQ(r0.camera.file.tum_match, TumMatch::Time);
  EXPECT_EQ(r0.camera.file.scale, 0.5);
  EXPECT_FALSE(r0.camera.provider);
  EXPECT_TRUE(entry_options(m[1], o, "out").camera.provider);
  EXPECT_TRUE(entry_options(m[4], o, "out").camera.poses.empty());

  const auto json = [](const std::string& entry) {
    return error_of([&] { parse_manifest("[{\"video\": \"a\"}, {\"video\": \"b\", " + entry + "}]", "m.json", ""); });
  };
  EXPECT_NE(json(R"("camera_pose": "p.json")").find("m.json: [1]: unknown field \"camera_pose\" (did you mean "
                                                    "\"camera_poses\"?"),
            std::string::npos);
  EXPECT_NE(json(R"("camera_poses": "p", "camera_poses_format": "kitti")")
                .find("m.json: [1]: \"camera_poses_format\": kitti not in {auto,tum,colmap,json}"),
            std::string::npos);
  EXPECT_NE(json(R"("camera_poses": "p", "camera_poses_match": "nearest")")
                .find("m.json: [1]: \"camera_poses_match\": nearest not in {index,time}"),
            std::string::npos);
  EXPECT_NE(json(R"("camera_motion": "guess")").find("m.json: [1]: \"camera_motion\": guess not in {none,estimate}"),
            std::string::npos);
  for (const char* scale : {"0", "-2.5"})
    EXPECT_NE(json(std::string(R"("camera_poses": "p", "camera_poses_scale": )") + scale)
                  .find(std::string("m.json: [1]: \"camera_poses_scale\": expected a number > 0 (metres per unit), "
                                    "got ") + scale),
              std::string::npos)
        << scale;
  EXPECT_NE(json(R"("camera_poses": "p", "camera_poses_scale": "2")")
                .find("m.json: [1]: \"camera_poses_scale\" must be a number"),
            std::string::npos);
  EXPECT_NE(json(R"("camera_poses": "p", "camera_poses_t0": null)").find("\"camera_poses_t0\" must be a number"),
            std::string::npos);
  EXPECT_NE(json(R"("camera_poses": 3)").find("m.json: [1]: \"camera_poses\" must be a non-empty string"),
            std::string::npos);
  EXPECT_NE(json(R"("camera_motion": true)").find("m.json: [1]: \"camera_motion\" must be a string"),
            std::string::npos);
  EXPECT_NE(json(R"("camera_poses_format": "tum")")
                .find("m.json: [1]: \"camera_poses_format\" without \"camera_poses\""),
            std::string::npos);
  EXPECT_NE(json(R"("camera_poses": "p", "camera_motion": "estimate")")
                .find("m.json: [1]: \"camera_poses\" and \"camera_motion\": \"estimate\" exclude each other"),
            std::string::npos);
}

TEST(BatchShard, ShardsCoverTheManifestExactlyOnce) {
  std::string text;
  for (int i = 0; i < 23; ++i) text += "v" + std::to_string(i) + ".mp4 b.json\n";
  const auto all = parse_manifest(text, "m.txt", "");
  for (int n = 1; n <= 6; ++n) {
    std::vector<int> seen(all.size(), 0);
    size_t lo = all.size(), hi = 0;
    for (int i = 0; i < n; ++i) {
      const auto part = select_shard(all, parse_shard(std::to_string(i) + "/" + std::to_string(n)));
      lo = std::min(lo, part.size());
      hi = std::max(hi, part.size());
      for (const auto& e : part) ++seen[size_t(e.index)];
    }
    for (size_t k = 0; k < seen.size(); ++k) EXPECT_EQ(seen[k], 1) << "entry " << k << " of " << n << " shards";
    EXPECT_LE(hi - lo, 1u) << n << " shards";
  }
  EXPECT_EQ(parse_shard("2/5").tag(), ".shard-2-of-5");
  EXPECT_EQ(parse_shard("0/1").tag(), "");
  for (const char* bad : {"3", "5/5", "-1/4", "1/0", "a/b", "1/2x", "/2", "1/"})
    EXPECT_NE(error_of([&] { parse_shard(bad); }).find(std::string("--shard '") + bad + "'"), std::string::npos)
        << bad;
}

TEST(BatchVideoDir, DoneMarkerAndCommit) {
  const fs::path out = temp_dir("dir");
  const std::string stage = staging_dir(out.string(), "clip");
  fs::create_directories(stage);
  write_file(fs::path(stage) / "a.npz", "first");
  write_file(fs::path(stage) / "summary.json", "{}");
  const nlohmann::json fp = {{"weights", "abc"}};
  const std::string final_dir = (out / "clip").string();
  EXPECT_EQ(check_done_marker(final_dir, fp, nullptr), DoneState::Missing);
  write_done_marker(stage, fp);
  commit_video_dir(stage, final_dir);
  EXPECT_FALSE(fs::exists(stage));
  EXPECT_EQ(check_done_marker(final_dir, fp, nullptr), DoneState::Complete);
  std::string why;
  EXPECT_EQ(check_done_marker(final_dir, {{"weights", "xyz"}}, &why), DoneState::Changed);
  EXPECT_NE(why.find("weights"), std::string::npos) << why;

  // A second commit replaces the folder whole.
  fs::create_directories(stage);
  write_file(fs::path(stage) / "a.npz", "second");
  write_done_marker(stage, fp);
  commit_video_dir(stage, final_dir);
  std::ifstream f(fs::path(final_dir) / "a.npz");
  std::string s;
  f >> s;
  EXPECT_EQ(s, "second");
  EXPECT_FALSE(fs::exists(fs::path(final_dir) / "summary.json"));
  EXPECT_FALSE(fs::exists(stage));
  EXPECT_EQ(check_done_marker(final_dir, fp, nullptr), DoneState::Complete);

  write_file(fs::path(final_dir) / "a.npz", "secxnd");  // same size, other bytes
  EXPECT_EQ(check_done_marker(final_dir, fp, &why), DoneState::Damaged);
  EXPECT_NE(why.find("a.npz"), std::string::npos) << why;
  fs::remove(fs::path(final_dir) / "a.npz");
  EXPECT_EQ(check_done_marker(final_dir, fp, &why), DoneState::Damaged);
  write_file(fs::path(final_dir) / ".done", "{\"files\": [");
  EXPECT_EQ(check_done_marker(final_dir, fp, &why), DoneState::Damaged);

  fs::create_directories(stage);
  write_file(fs::path(stage) / "x", "half");
  discard_staging(out.string(), "clip");
  EXPECT_FALSE(fs::exists(stage));
  fs::remove_all(out);
}

// Names many processes create side by side in one shared folder: host, PID and a random part.
TEST(BatchInstanceId, HostPidAndRandom) {
  std::string host;
  long pid = 0;
  ASSERT_TRUE(parse_instance_id(instance_id(), &host, &pid)) << instance_id();
  EXPECT_EQ(host, host_name_for_files());
  EXPECT_EQ(pid, long(::getpid()));
  EXPECT_EQ(instance_id(), instance_id()) << "fixed for the process";
  EXPECT_NE(unique_name_part(), unique_name_part()) << "a fresh random part each call";
  EXPECT_NE(staging_dir("/r", "clip").find("/r/.partial/clip/" + instance_id()), std::string::npos)
      << staging_dir("/r", "clip");
  for (const char* bad : {"", "12345", "h.12.abc", "h.x.0badc0de", ".12.0badc0de"})
    EXPECT_FALSE(parse_instance_id(bad, nullptr, nullptr)) << bad;
}

// One holder per video: a second taker (another open file, as another process would have) is
// refused with the holder's name; after release the lock file is gone and the video free again.
TEST(BatchVideoLock, OneHolderAtATime) {
  const fs::path out = temp_dir("lock");
  std::string holder;
  auto a = VideoLock::try_take(out.string(), "clip", &holder);
  ASSERT_TRUE(a);
  EXPECT_TRUE(a->warning().empty()) << a->warning();
  const fs::path lock = fs::path(video_work_dir(out.string(), "clip")) / ".lock";
  EXPECT_TRUE(fs::exists(lock));
  EXPECT_FALSE(VideoLock::try_take(out.string(), "clip", &holder));
  EXPECT_EQ(holder, "host " + host_name_for_files() + " pid " + std::to_string(::getpid()));
  auto other = VideoLock::try_take(out.string(), "other", &holder);
  EXPECT_TRUE(other) << "another video's lock is its own";
  other.reset();
  a->release();
  EXPECT_FALSE(fs::exists(lock));
  EXPECT_FALSE(fs::exists(out / ".partial")) << "the last lock takes .partial with it";
  auto b = VideoLock::try_take(out.string(), "clip", &holder);
  EXPECT_TRUE(b);
  b.reset();
  fs::remove_all(out);
}

// Every window of two demo videos, run one window per call (as `haptic run` does) twice, and in
// shuffled groups across both videos. docs/batch.md, "Reproducibility": the same call again
// gives the same bytes on both backends; grouped calls give the same bytes on Vulkan, and on the
// cpu backend (a larger product may split its sums or take another GEMM library) agree within
// 1e-5 x max(1, largest magnitude) per array.
void grouping_leaves_results_unchanged(Backend backend) {
  const bool exact = backend == Backend::Vulkan;
  const fs::path dir = temp_dir(std::string("group_") + backend_name(backend));
  const DemoScene a = make_demo_scene((dir / "a").string(), 3, 4);
  const DemoScene b = make_demo_scene((dir / "b").string(), 4, 5);
  const Weights w = load_weights(a.weights);
  const ManoModel mano = *mano_from_weights(w);
  NetworkOptions no;
  no.backend = backend;
  auto net = make_network(w, no, &mano);
  RunOptions opts;
  opts.quiet = true;
  opts.smoothing = BoxSmoothing::None;  // the boxes do not matter here, only the grouping
  opts.window = 3;                      // short windows: several per video, quickly

  struct Item {
    size_t video, window;
    std::vector<ClipTensors> clips;
    std::vector<ClipOut> alone;
  };
  std::vector<Item> items;
  int T = 0;
  for (size_t v = 0; v < 2; ++v) {
    const DemoScene& s = v ? b : a;
    opts.video = s.video;
    opts.boxes = s.boxes;
    VideoSource video(s.video);
    const VideoPlan plan = plan_video(opts, net->config(), video);
    T = plan.T;
    WindowProducer producer(plan, video, s.video);
    StageTimes times;
    for (size_t k = 0; k < producer.windows(); ++k) {
      Item it{v, k, producer.produce(k, times), {}};
      std::vector<const ClipTensors*> ptrs;
      for (const auto& c : it.clips) ptrs.push_back(&c);
      it.alone = run_clips(*net, mano, ptrs, T);
      // The same call again: bit for bit on either backend.
      const std::vector<ClipOut> again = run_clips(*net, mano, ptrs, T);
      for (size_t c = 0; c < again.size(); ++c)
        for (size_t t = 0; t < again[c].size(); ++t) {
          const SlotOut& x = again[c][t];
          const SlotOut& y = it.alone[c][t];
          const std::vector<float> hx = {x.s, x.ux, x.uy, x.depth}, hy = {y.s, y.ux, y.uy, y.depth};
          EXPECT_TRUE(same_bytes(hx, hy) && same_bytes(again[c][t].vertices, it.alone[c][t].vertices) &&
                      same_bytes(again[c][t].joints, it.alone[c][t].joints) &&
                      same_bytes(again[c][t].R, it.alone[c][t].R) && same_bytes(again[c][t].betas, it.alone[c][t].betas))
              << "rerun of video " << v << " window " << k << " clip " << c << " slot " << t;
        }
      items.push_back(std::move(it));
    }
  }
  ASSERT_GE(items.size(), 4u);
  std::mt19937 rng(7);
  std::vector<size_t> order(items.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  double worst = 0;  // the cpu backend's largest grouped-vs-alone difference, over the scale
  // Groups of 3 windows, then one group of everything.
  for (size_t group : {size_t(3), items.size()}) {  // mixed groups, then every window at once
    for (size_t g = 0; g < order.size(); g += group) {
      std::vector<const ClipTensors*> ptrs;
      std::vector<std::pair<size_t, size_t>> who;  // (item, clip)
      for (size_t i = g; i < std::min(order.size(), g + group); ++i)
        for (size_t c = 0; c < items[order[i]].clips.size(); ++c) {
          ptrs.push_back(&items[order[i]].clips[c]);
          who.emplace_back(order[i], c);
        }
      const auto outs = run_clips(*net, mano, ptrs, T);
      for (size_t k = 0; k < who.size(); ++k) {
        const ClipOut& x = outs[k];
        const ClipOut& y = items[who[k].first].alone[who[k].second];
        SCOPED_TRACE("group of " + std::to_string(ptrs.size()) + " clips, video " +
                     std::to_string(items[who[k].first].video) + " window " +
                     std::to_string(items[who[k].first].window) + " clip " + std::to_string(who[k].second));
        ASSERT_EQ(x.size(), y.size());
        for (size_t t = 0; t < x.size(); ++t) {
          const std::vector<float> hx = {x[t].s, x[t].ux, x[t].uy, x[t].depth};
          const std::vector<float> hy = {y[t].s, y[t].ux, y[t].uy, y[t].depth};
          const std::pair<const std::vector<float>*, const std::vector<float>*> pairs[] = {
              {&hx, &hy}, {&x[t].R, &y[t].R}, {&x[t].betas, &y[t].betas},
              {&x[t].vertices, &y[t].vertices}, {&x[t].joints, &y[t].joints}};
          const char* names[] = {"camera/depth", "R", "betas", "vertices", "joints"};
          for (size_t q = 0; q < 5; ++q) {
            if (exact) {
              EXPECT_TRUE(same_bytes(*pairs[q].first, *pairs[q].second)) << names[q] << ", slot " << t;
            } else {
              ASSERT_EQ(pairs[q].first->size(), pairs[q].second->size());
              const double scale = std::max(1.0, test::max_abs(*pairs[q].second));
              worst = std::max(worst, test::max_abs_diff(*pairs[q].first, *pairs[q].second) / scale);
              EXPECT_LE(test::max_abs_diff(*pairs[q].first, *pairs[q].second), 1e-5 * scale)
                  << names[q] << ", slot " << t;
            }
          }
        }
      }
    }
  }
  if (!exact) std::printf("cpu backend, grouped vs alone: largest difference %.3g x the scale\n", worst);
  fs::remove_all(dir);
}

// A device whose memory holds the activations of `fits` clips per call: a larger call fails as
// the engine fails it (hvk::OutOfDeviceMemory) before anything runs; otherwise the real network.
class SmallDevice : public Network {
 public:
  SmallDevice(Network& net, int fits) : net_(net), fits_(fits) {}
  const ModelConfig& config() const override { return net_.config(); }
  NetOutputs run(const WindowInput& in, bool want_features) override {
    ++calls_;
    if (in.B > fits_)
      throw hvk::OutOfDeviceMemory("cannot allocate the activations of " + std::to_string(in.B) + " clips");
    return net_.run(in, want_features);
  }
  std::string device_name() const override { return net_.device_name(); }
  int calls() const { return calls_; }

 private:
  Network& net_;
  int fits_, calls_ = 0;
};

// docs/batch.md: a call that does not fit the device's memory runs in halves and the batch
// groups fewer clips from then on, with the same bytes (Vulkan's grouping is exact); one clip
// that does not fit is the engine's error.
TEST(BatchGrouping, ACallBeyondTheDeviceMemoryRunsInHalves) {
  const fs::path dir = temp_dir("fitting");
  const DemoScene a = make_demo_scene((dir / "a").string(), 3, 4);
  const Weights w = load_weights(a.weights);
  const ManoModel mano = *mano_from_weights(w);
  NetworkOptions no;
  no.backend = Backend::Vulkan;
  auto net = make_network(w, no, &mano);
  RunOptions opts;
  opts.quiet = true;
  opts.smoothing = BoxSmoothing::None;
  opts.window = 3;
  opts.video = a.video;
  opts.boxes = a.boxes;
  VideoSource video(a.video);
  const VideoPlan plan = plan_video(opts, net->config(), video);
  WindowProducer producer(plan, video, a.video);
  StageTimes times;
  std::vector<ClipTensors> clips;
  for (size_t k = 0; k < producer.windows(); ++k)
    for (auto& c : producer.produce(k, times)) clips.push_back(std::move(c));
  ASSERT_GE(clips.size(), 3u);
  std::vector<const ClipTensors*> ptrs;
  for (const auto& c : clips) ptrs.push_back(&c);

  SmallDevice small(*net, 1);
  size_t limit = 8;
  testing::internal::CaptureStderr();
  const std::vector<ClipOut> fitted = run_clips_fitting(small, mano, ptrs, plan.T, limit, false);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(limit, 1u);
  EXPECT_NE(err.find("does not fit the device's memory"), std::string::npos) << err;
  // One line per drop of the limit (halving N clips down to 1 drops it about log2 N times).
  const size_t lines = size_t(std::count(err.begin(), err.end(), '\n'));
  EXPECT_GE(lines, 1u) << err;
  EXPECT_LE(lines, 4u) << err;
  ASSERT_EQ(fitted.size(), clips.size());
  for (size_t c = 0; c < clips.size(); ++c) {
    const std::vector<ClipOut> alone = run_clips(*net, mano, {ptrs[c]}, plan.T);
    for (size_t t = 0; t < alone[0].size(); ++t) {
      EXPECT_TRUE(same_bytes(fitted[c][t].vertices, alone[0][t].vertices)) << "clip " << c << " slot " << t;
      EXPECT_TRUE(same_bytes(fitted[c][t].joints, alone[0][t].joints)) << "clip " << c << " slot " << t;
    }
  }
  // Two fit: the first split leaves calls of at most two.
  SmallDevice two(*net, 2);
  limit = 8;
  EXPECT_EQ(run_clips_fitting(two, mano, ptrs, plan.T, limit, true).size(), clips.size());
  EXPECT_EQ(limit, ptrs.size() > 2 ? 2u : 8u);
  SmallDevice none(*net, 0);
  limit = 8;
  EXPECT_THROW(run_clips_fitting(none, mano, {ptrs[0]}, plan.T, limit, true), hvk::OutOfDeviceMemory);
  fs::remove_all(dir);
}

TEST(BatchGrouping, ClipsOfManyVideosInOneCallCpu) { grouping_leaves_results_unchanged(Backend::Cpu); }
TEST(BatchGrouping, ClipsOfManyVideosInOneCallVulkan) { grouping_leaves_results_unchanged(Backend::Vulkan); }

}  // namespace
}  // namespace haptic
