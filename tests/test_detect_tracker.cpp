// The video control flow (hand_tracker.h) on a fake pair of models that "see" coloured squares:
// the palm fake finds the squares in its 192x192 input and regresses their boxes onto the nearest
// anchor; the landmark fake finds the square in its crop and places a fixed upright hand shape on
// it (presence high when a square is there, handedness from its colour). So the tracker's whole
// geometry runs for real (letterbox, crops, projection, next ROIs), and the tests check the
// MediaPipe control flow, the track ids through a gap, the sides and the output files.
#include "host/detect/detect_drawing.h"
#include "host/detect/detect_outputs.h"
#include "host/detect/detect_video.h"
#include "host/detect/hand_sides.h"
#include "host/detect/hand_tracker.h"
#include "host/detect/palm_anchors.h"
#include "host/detect/rect_association.h"
#include "host/refine/keypoints_file.h"
#include "host/video_source.h"
#include "tests/testutil.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

using namespace haptic;
using namespace haptic::detect;

namespace {

// A hand in a synthetic frame: a filled square; red = right (handedness 0.9 at full red), blue =
// left (0.1).
struct Square {
  float cx, cy, side;
  cv::Vec3b rgb;
};

cv::Mat frame_of(const std::vector<Square>& sq, int W = 320, int H = 240) {
  cv::Mat m(H, W, CV_8UC3, cv::Scalar::all(0));
  for (const Square& s : sq)
    cv::rectangle(m, cv::Rect(cv::Point(int(s.cx - s.side / 2), int(s.cy - s.side / 2)),
                              cv::Size(int(s.side), int(s.side))),
                  cv::Scalar(s.rgb[0], s.rgb[1], s.rgb[2]), cv::FILLED);
  return m;
}

// Bright pixels (any channel > 0.3) of an S x S x 3 tensor: their bounding box and mean colour.
struct Blob {
  int count = 0;
  float x1 = 1e9f, y1 = 1e9f, x2 = -1e9f, y2 = -1e9f, r = 0, b = 0;
};

std::vector<Blob> blobs(const float* t, int S) {
  cv::Mat mask(S, S, CV_8U);
  for (int i = 0; i < S * S; ++i)
    mask.data[i] = std::max({t[3 * i], t[3 * i + 1], t[3 * i + 2]}) > 0.3f ? 255 : 0;
  cv::Mat labels;
  const int n = cv::connectedComponents(mask, labels, 8, CV_32S);
  std::vector<Blob> out(std::max(0, n - 1));
  for (int y = 0; y < S; ++y)
    for (int x = 0; x < S; ++x) {
      const int l = labels.at<int>(y, x);
      if (l == 0) continue;
      Blob& b = out[l - 1];
      ++b.count;
      b.x1 = std::min(b.x1, float(x)), b.y1 = std::min(b.y1, float(y));
      b.x2 = std::max(b.x2, float(x + 1)), b.y2 = std::max(b.y2, float(y + 1));
      b.r += t[3 * (y * S + x)], b.b += t[3 * (y * S + x) + 2];
    }
  return out;
}

// The hand drawn by the landmark fake, in units of the square's side around its centre: wrist at
// the bottom, fingers up, and the index and ring MCPs' mean with the middle MCP straight above the
// wrist, so the ROI it gives stays upright. Its 12-point subset spans x -0.39..0.4, y -0.07..0.45:
// the next ROI is 1.58 sides square, 0.14 sides below the square's centre.
std::array<float, 42> hand_shape() {
  std::array<float, 42> p{};
  auto set = [&](int k, float x, float y) { p[2 * k] = x, p[2 * k + 1] = y; };
  set(0, 0, 0.45f);
  for (int j = 1; j <= 4; ++j) set(j, -0.15f - 0.08f * j, 0.35f - 0.12f * j);  // thumb
  for (int f = 0; f < 4; ++f)
    for (int j = 0; j < 4; ++j) set(5 + 4 * f + j, -0.2f + 0.2f * f, 0.05f - 0.12f * j);
  return p;
}

class FakeModels : public HandModels {
 public:
  int palm_calls = 0, landmark_calls = 0;
  float palm_scale = 1.f;  // palm boxes this many times their usual size (a poor palm fit)
  std::vector<int> landmark_batch;  // crops per landmarks() call

  std::vector<PalmRaw> palm(std::span<const float> images, int n) override {
    ++palm_calls;
    EXPECT_EQ(images.size(), size_t(n) * 192 * 192 * 3);
    std::vector<PalmRaw> out(n);
    const auto& anchors = palm_anchors();
    for (int i = 0; i < n; ++i) {
      PalmRaw& r = out[i];
      r.regressors.assign(2016 * 18, 0.f);
      r.logits.assign(2016, -10.f);
      for (const Blob& b : blobs(images.data() + size_t(i) * 192 * 192 * 3, 192)) {
        if (b.count < 20) continue;
        // A palm box 0.6 sides wide, 0.44 sides below the centre: its ROI (2.6 boxes, shifted half
        // a box up) then matches the one the landmark fake's hand gives, as real palms and hands do.
        const float s = 0.6f * (b.x2 - b.x1) * palm_scale;
        const float cx = (b.x1 + b.x2) / 2, cy = (b.y1 + b.y2) / 2 + 0.44f * (b.x2 - b.x1);
        const int gx = std::min(23, int(cx / 8)), gy = std::min(23, int(cy / 8));
        const int a = (gy * 24 + gx) * 2;
        float* q = &r.regressors[a * 18];
        q[0] = cx - anchors[a].x * 192, q[1] = cy - anchors[a].y * 192, q[2] = s, q[3] = s;
        q[4] = q[0], q[5] = q[1] + s / 2;  // keypoint 0, the wrist: below the centre
        q[8] = q[0], q[9] = q[1] - s / 2;  // keypoint 2, middle MCP: above
        r.logits[a] = 5.f;
      }
    }
    return out;
  }

  std::vector<LandmarkRaw> landmarks(std::span<const float> crops, int n) override {
    ++landmark_calls;
    landmark_batch.push_back(n);
    EXPECT_EQ(crops.size(), size_t(n) * 224 * 224 * 3);
    std::vector<LandmarkRaw> out(n);
    const auto shape = hand_shape();
    for (int i = 0; i < n; ++i) {
      LandmarkRaw& r = out[i];
      r.presence = 0.02f, r.handedness = 0.5f;
      r.xyz.fill(0.f), r.world.fill(0.f);
      auto bl = blobs(crops.data() + size_t(i) * 224 * 224 * 3, 224);
      auto best = std::max_element(bl.begin(), bl.end(), [](auto& a, auto& b) { return a.count < b.count; });
      if (best == bl.end() || best->count < 200) continue;
      const float cx = (best->x1 + best->x2) / 2, cy = (best->y1 + best->y2) / 2;
      const float s = std::max(best->x2 - best->x1, best->y2 - best->y1);
      for (int k = 0; k < 21; ++k) {
        r.xyz[3 * k] = cx + shape[2 * k] * s;
        r.xyz[3 * k + 1] = cy + shape[2 * k + 1] * s;
        r.world[3 * k] = shape[2 * k] * 0.08f;
        r.world[3 * k + 1] = shape[2 * k + 1] * 0.08f;
      }
      r.presence = 0.97f;
      // Red fraction of the blob's colour: 1 for pure red, 0 for pure blue.
      r.handedness = best->r / (best->r + best->b + 1e-6f);
    }
    return out;
  }
};

const cv::Vec3b kRed{230, 20, 20}, kBlue{20, 20, 230};

}  // namespace

TEST(RectAssociation, TrackedRectsWinAndPalmsDeduplicate) {
  NormRect a{0.3f, 0.3f, 0.2f, 0.2f, 0.f}, a2{0.31f, 0.3f, 0.2f, 0.2f, 0.5f}, b{0.7f, 0.7f, 0.2f, 0.2f, 0.f};
  auto out = associate_rects({a, b}, {{a2, 7}});
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].track_id, -1);  // b, from the palm
  EXPECT_FLOAT_EQ(out[0].rect.cx, 0.7f);
  EXPECT_EQ(out[1].track_id, 7);  // a2 replaced a
  EXPECT_FLOAT_EQ(out[1].rect.rot, 0.5f);
  // Two palm rects of one hand: the later one stays. IoU 1/3, under the threshold, keeps both.
  out = associate_rects({a, a2}, {});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_FLOAT_EQ(out[0].rect.cx, 0.31f);
  NormRect c{0.4f, 0.3f, 0.2f, 0.2f, 0.f};  // IoU = 0.02 / 0.06
  EXPECT_EQ(associate_rects({a, c}, {}).size(), 2u);
}

TEST(HandTracker, TracksTwoHandsAndSkipsPalmWhenFull) {
  FakeModels m;
  HandTracker tr(m);
  FrameHands f0 = tr.process(frame_of({{90, 120, 40, kRed}, {230, 120, 40, kBlue}}));
  EXPECT_TRUE(f0.palm_ran);
  ASSERT_EQ(f0.hands.size(), 2u);
  for (const TrackedHand& h : f0.hands) {
    EXPECT_TRUE(h.from_palm);
    // The landmark box spans the fake hand shape: x -0.47..0.4 of the square's side.
    const float cx = (h.box.x1 + h.box.x2) / 2;
    EXPECT_NEAR(h.box.x2 - h.box.x1, 0.87f * 40, 2.5f);
    EXPECT_TRUE(std::fabs(cx - 90) < 4 || std::fabs(cx - 230) < 4) << cx;
  }
  EXPECT_EQ(m.palm_calls, 1);
  EXPECT_EQ(m.landmark_calls, 1);
  EXPECT_EQ(m.landmark_batch.back(), 2);
  const int id_red = f0.hands[0].box.x1 < 160 ? f0.hands[0].track_id : f0.hands[1].track_id;
  // Both tracked: the next frames run no palm detection and keep the ids while the hands move.
  for (int t = 1; t <= 5; ++t) {
    FrameHands f = tr.process(frame_of({{90.f + 4 * t, 120, 40, kRed}, {230.f - 3 * t, 124, 40, kBlue}}));
    EXPECT_FALSE(f.palm_ran);
    ASSERT_EQ(f.hands.size(), 2u);
    for (const TrackedHand& h : f.hands) {
      EXPECT_FALSE(h.from_palm);
      const bool red = (h.box.x1 + h.box.x2) / 2 < 160;
      EXPECT_EQ(h.track_id == id_red, red);
      if (red) {
        EXPECT_NEAR((h.box.x1 + h.box.x2) / 2, 90.f + 4 * t, 4.f);
      }
    }
  }
  EXPECT_EQ(m.palm_calls, 1);
  EXPECT_EQ(m.landmark_calls, 6);
}

TEST(HandTracker, IdSurvivesAShortGapNearByButNotALongOneOrFarAway) {
  FakeModels m;
  TrackerOptions opt;
  opt.max_gap = 3;
  HandTracker tr(m, opt);
  const Square a{100, 120, 40, kRed};
  ASSERT_EQ(tr.process(frame_of({a})).hands.size(), 1u);
  // One hand tracked of two allowed: palm detection runs on every frame (as in MediaPipe).
  FrameHands f = tr.process(frame_of({a}));
  EXPECT_TRUE(f.palm_ran);
  ASSERT_EQ(f.hands.size(), 1u);
  const int id = f.hands[0].track_id;
  EXPECT_FALSE(f.hands[0].from_palm);  // the tracked ROI won the association
  for (int t = 0; t < 3; ++t) EXPECT_TRUE(tr.process(frame_of({})).hands.empty());
  // Back after 3 missing frames, 15 px away: the same id.
  f = tr.process(frame_of({{115, 120, 40, kRed}}));
  ASSERT_EQ(f.hands.size(), 1u);
  EXPECT_TRUE(f.hands[0].from_palm);
  EXPECT_EQ(f.hands[0].track_id, id);
  // Gone for 4 frames (more than max_gap): a new id.
  for (int t = 0; t < 4; ++t) tr.process(frame_of({}));
  f = tr.process(frame_of({{115, 120, 40, kRed}}));
  ASSERT_EQ(f.hands.size(), 1u);
  const int id2 = f.hands[0].track_id;
  EXPECT_NE(id2, id);
  // Gone one frame, back far away (more than one box away): a new id again.
  tr.process(frame_of({}));
  f = tr.process(frame_of({{260, 120, 40, kRed}}));
  ASSERT_EQ(f.hands.size(), 1u);
  EXPECT_NE(f.hands[0].track_id, id2);
  EXPECT_NE(f.hands[0].track_id, id);
}

TEST(HandTracker, MaxHandsOneKeepsTheBestPalmAndNeverRedetects) {
  FakeModels m;
  TrackerOptions opt;
  opt.max_hands = 1;
  HandTracker tr(m, opt);
  auto f = tr.process(frame_of({{90, 120, 40, kRed}, {230, 120, 40, kBlue}}));
  EXPECT_EQ(f.palms.size(), 2u);
  EXPECT_EQ(f.hands.size(), 1u);
  EXPECT_EQ(m.landmark_batch.back(), 1);
  f = tr.process(frame_of({{90, 120, 40, kRed}, {230, 120, 40, kBlue}}));
  EXPECT_FALSE(f.palm_ran);
  EXPECT_EQ(f.hands.size(), 1u);
}

TEST(HandSides, VoteConflictAndOutputs) {
  FakeModels m;
  HandTracker tr(m);
  // Both squares reddish: both claim right; the redder (more confident) one keeps it.
  const cv::Vec3b red{230, 20, 20}, pinkish{200, 20, 90};
  std::vector<FrameHands> frames;
  for (int t = 0; t < 4; ++t) frames.push_back(tr.process(frame_of({{90, 120, 40, red}, {230, 120, 40, pinkish}})));
  frames.push_back(tr.process(frame_of({})));  // a frame with no hands
  auto sides = assign_sides(frames);
  ASSERT_EQ(sides.size(), 2u);
  int right_id = -1, left_id = -1;
  for (const TrackedHand& h : frames[0].hands) ((h.box.x1 < 160) ? right_id : left_id) = h.track_id;
  EXPECT_FALSE(sides.at(right_id).left);
  EXPECT_FALSE(sides.at(right_id).flipped);
  EXPECT_TRUE(sides.at(left_id).left);
  EXPECT_TRUE(sides.at(left_id).flipped);
  EXPECT_GT(sides.at(left_id).vote, 0);  // it did vote right
  EXPECT_EQ(sides.at(right_id).frames, 4);

  auto tracks = side_tracks(frames, sides);
  ASSERT_EQ(tracks.size(), 2u);
  EXPECT_EQ(tracks[0].id, "right");
  EXPECT_EQ(tracks[1].id, "left");
  ASSERT_EQ(tracks[0].boxes.size(), 5u);
  EXPECT_FALSE(tracks[0].boxes[4].has_value());
  ASSERT_TRUE(tracks[0].boxes[0].has_value());
  EXPECT_LT(tracks[0].boxes[0]->x2, 160.f);

  // The files read back with the project's own readers and checks.
  haptic::test::TempDir dir;
  write_detect_files(dir.p.string(), tracks);
  BoxesFile bf = read_boxes_file(dir / "boxes.json");
  check_boxes_against_video(bf, 5, 320, 240, dir / "boxes.json");
  ASSERT_EQ(bf.tracks.size(), 2u);
  EXPECT_EQ(bf.tracks[0].id, "right");
  EXPECT_FALSE(bf.tracks[0].left);
  EXPECT_TRUE(bf.tracks[1].left);
  EXPECT_NEAR(bf.tracks[0].boxes[0]->x1, tracks[0].boxes[0]->x1, 1e-3);
  auto kp = refine::read_keypoints_file(dir / "keypoints.json", 21);
  refine::check_keypoints_against_run(kp, {{"right", 5}, {"left", 5}}, dir / "keypoints.json");
  const auto& r = kp.tracks.at("right");
  EXPECT_EQ(r.present[0], 1);
  EXPECT_EQ(r.present[4], 0);
  EXPECT_NEAR(r.xyc[0], frames[0].hands[0].box.x1 < 160 ? frames[0].hands[0].pixels[0]
                                                        : frames[0].hands[1].pixels[0], 1e-3);
  EXPECT_NEAR(r.xyc[2], 0.97f, 1e-6);  // the presence as every point's confidence
  BoxesFile mem = to_boxes_file(tracks);
  EXPECT_EQ(mem.tracks.size(), 2u);
  EXPECT_EQ(mem.tracks[1].boxes.size(), 5u);
}

// --max-hands 4 (issue 24): a third and fourth hand at once are written too, as right_1 /
// left_1, not dropped; tracks that never meet still share their side's track.
TEST(HandSides, EveryTrackIsWrittenAndSeparateTracksShareASide) {
  auto hand = [](int id, float handed) {
    TrackedHand h;
    h.track_id = id;
    h.landmarks.handedness = handed;
    h.landmarks.presence = 1.f;  // the side evidence weighs by presence (palm score unknown: 1)
    h.box = {0, 0, 10, 10};
    return h;
  };
  // Ids 0, 1, 3 and 4 at once (0, 1, 3 vote right, 4 left), then 2 (right) alone later. Settled
  // by strength (weights |2h-1|: 0: 2 x 0.9, 1: 2 x 0.6, 2: 0.8, 4: 0.8, 3: 0.4): 0 right; 1
  // loses right to 0 and takes left; 4 finds both taken: left_1, its voted side's next track;
  // 3 likewise right_1.
  std::vector<FrameHands> frames(3);
  frames[0].hands = {hand(0, 0.95f), hand(1, 0.8f), hand(3, 0.7f), hand(4, 0.1f)};
  frames[1].hands = {hand(0, 0.95f), hand(1, 0.8f)};
  frames[2].hands = {hand(2, 0.9f)};
  auto s = assign_sides(frames);
  EXPECT_FALSE(s.at(0).left);
  EXPECT_EQ(s.at(0).lane, 0);
  EXPECT_TRUE(s.at(1).left);
  EXPECT_TRUE(s.at(1).flipped);
  EXPECT_EQ(s.at(1).lane, 0);
  EXPECT_TRUE(s.at(4).left);
  EXPECT_EQ(s.at(4).lane, 1);
  EXPECT_FALSE(s.at(3).left);
  EXPECT_FALSE(s.at(3).flipped);
  EXPECT_EQ(s.at(3).lane, 1);
  EXPECT_FALSE(s.at(2).left);  // never with 0: may be right too
  EXPECT_EQ(s.at(2).lane, 0);
  auto tracks = side_tracks(frames, s);
  std::vector<std::string> ids;
  for (const auto& t : tracks) ids.push_back(t.id);
  EXPECT_EQ(ids, (std::vector<std::string>{"right", "left", "right_1", "left_1"}));
  ASSERT_EQ(tracks.size(), 4u);
  EXPECT_EQ(tracks[0].track_ids, (std::vector<int>{0, 0, 2}));
  EXPECT_EQ(tracks[1].track_ids, (std::vector<int>{1, 1, -1}));
  EXPECT_EQ(tracks[2].track_ids, (std::vector<int>{3, -1, -1}));
  EXPECT_EQ(tracks[3].track_ids, (std::vector<int>{4, -1, -1}));
  // The boxes file holds every track, each with its side.
  const BoxesFile bf = to_boxes_file(tracks);
  ASSERT_EQ(bf.tracks.size(), 4u);
  EXPECT_EQ(bf.tracks[3].id, "left_1");
  EXPECT_TRUE(bf.tracks[3].left);
  EXPECT_EQ(output_track_id(false, 2), "right_2");
}

TEST(DetectDrawing, BonesAndPixelsDrawn) {
  ASSERT_EQ(hand_bones().size(), 20u);
  EXPECT_EQ(hand_bones()[0], std::make_pair(0, 1));
  EXPECT_EQ(hand_bones()[4], std::make_pair(0, 5));
  EXPECT_EQ(hand_bones()[19], std::make_pair(19, 20));
  FakeModels m;
  HandTracker tr(m);
  std::vector<FrameHands> frames = {tr.process(frame_of({{160, 120, 60, kRed}}))};
  auto sides = assign_sides(frames);
  cv::Mat bgr(240, 320, CV_8UC3, cv::Scalar::all(0));
  draw_detect_frame(bgr, frames[0], sides);
  // The wrist (landmark 0) is drawn white; the box edge in the right-hand colour.
  const TrackedHand& h = frames[0].hands[0];
  const cv::Vec3b wrist = bgr.at<cv::Vec3b>(int(std::lround(h.pixels[1])), int(std::lround(h.pixels[0])));
  EXPECT_EQ(wrist, cv::Vec3b(255, 255, 255));
  EXPECT_GT(cv::countNonZero(bgr.reshape(1) > 0), 200);
}

// A hand at the right edge of a narrow frame: its label "#0 right" is moved inside the frame,
// not cut (issue 24). The box and skeleton lie left of the last columns; only a cut label
// would reach them.
TEST(DetectDrawing, LabelsStayInsideTheFrame) {
  TrackedHand h;
  h.track_id = 0;
  h.landmarks.handedness = 0.9f;
  for (int k = 0; k < kLandmarks; ++k) h.pixels[2 * k] = 96.f, h.pixels[2 * k + 1] = 60.f + k;
  h.box = {94, 58, 100, 84};
  FrameHands f;
  f.hands = {h};
  std::map<int, TrackSide> sides;
  sides[0].track_id = 0;
  cv::Mat bgr(200, 120, CV_8UC3, cv::Scalar::all(0));
  draw_detect_frame(bgr, f, sides);
  const cv::Mat edge = bgr.colRange(bgr.cols - 3, bgr.cols).reshape(1);
  EXPECT_EQ(cv::countNonZero(edge), 0) << "the label runs off the frame's right edge";
  EXPECT_GT(cv::countNonZero(bgr.colRange(0, 90).reshape(1)), 20) << "the label is drawn left of the box";
}

// The video is drawn scaled: the hands' pixels follow the frame (a 4K clip's detect.mp4 at 1280).
TEST(DetectDrawing, ScaledFramesScaleTheHands) {
  FakeModels m;
  HandTracker tr(m);
  std::vector<FrameHands> frames = {tr.process(frame_of({{160, 120, 60, kRed}}))};
  auto sides = assign_sides(frames);
  cv::Mat half(120, 160, CV_8UC3, cv::Scalar::all(0));
  draw_detect_frame(half, frames[0], sides, {320, 240});
  const TrackedHand& h = frames[0].hands[0];
  const int x = int(std::lround((h.pixels[0] + 0.5f) * 0.5f - 0.5f)), y = int(std::lround((h.pixels[1] + 0.5f) * 0.5f - 0.5f));
  EXPECT_EQ(half.at<cv::Vec3b>(y, x), cv::Vec3b(255, 255, 255));
}

// Palm passes run ahead in batches (as on a GPU) give the same frames as one pass per frame:
// the frames that need palm detection take their precomputed outputs, in fewer palm() calls.
TEST(DetectVideo, PalmBatchesAheadGiveTheSameTracks) {
  haptic::test::TempDir dir;
  const std::string frames_dir = dir / "frames";
  std::filesystem::create_directories(frames_dir);
  for (int t = 0; t < 11; ++t) {  // one hand: palm detection runs on every frame
    cv::Mat bgr;
    cv::cvtColor(frame_of({{80.f + 4 * t, 120, 44, kRed}}), bgr, cv::COLOR_RGB2BGR);
    char name[32];
    std::snprintf(name, sizeof name, "/%03d.png", t);
    ASSERT_TRUE(cv::imwrite(frames_dir + name, bgr));
  }
  DetectOptions opt;
  opt.quiet = true;
  opt.video = false;
  opt.palm_batch = 1;
  FakeModels one;
  const DetectResult a = detect_video(frames_dir, dir / "a", one, opt);
  opt.palm_batch = 4;
  FakeModels four;
  const DetectResult b = detect_video(frames_dir, dir / "b", four, opt);
  EXPECT_EQ(one.palm_calls, 11);
  EXPECT_EQ(four.palm_calls, 3);  // 4 + 4 + 3 frames
  ASSERT_EQ(a.per_frame.size(), b.per_frame.size());
  EXPECT_EQ(a.palm_frames, b.palm_frames);
  for (size_t f = 0; f < a.per_frame.size(); ++f) {
    ASSERT_EQ(a.per_frame[f].hands.size(), b.per_frame[f].hands.size()) << f;
    for (size_t h = 0; h < a.per_frame[f].hands.size(); ++h)
      EXPECT_EQ(a.per_frame[f].hands[h].pixels, b.per_frame[f].hands[h].pixels) << f;
  }
}

TEST(DetectVideo, FolderOfFramesToBoxesKeypointsAndVideo) {
  // 12 frames: a right (red) hand throughout moving right, a left (blue) one that leaves for
  // frames 5-7 and comes back near where it was.
  haptic::test::TempDir dir;
  const std::string frames_dir = dir / "frames", out = dir / "out";
  std::filesystem::create_directories(frames_dir);
  for (int t = 0; t < 12; ++t) {
    std::vector<Square> sq = {{80.f + 3 * t, 120, 44, kRed}};
    if (t < 5 || t > 7) sq.push_back({240, 110.f + t, 44, kBlue});
    cv::Mat bgr;
    cv::cvtColor(frame_of(sq), bgr, cv::COLOR_RGB2BGR);
    char name[32];
    std::snprintf(name, sizeof name, "/%03d.png", t);
    ASSERT_TRUE(cv::imwrite(frames_dir + name, bgr));
  }
  FakeModels m;
  DetectOptions opt;
  opt.quiet = true;
  DetectResult r = detect_video(frames_dir, out, m, opt);
  EXPECT_EQ(r.frames, 12);
  EXPECT_EQ(r.hand_frames, 12 + 9);
  EXPECT_EQ(r.tracks, 2);  // the left hand kept its id through the 3-frame gap
  EXPECT_EQ(m.palm_calls, r.palm_frames);
  EXPECT_EQ(m.landmark_calls, 12);  // one batched call per frame
  ASSERT_EQ(r.sides.size(), 2u);
  EXPECT_EQ(r.sides[0].id, "right");
  EXPECT_EQ(r.sides[1].id, "left");
  EXPECT_FALSE(r.sides[1].boxes[6].has_value());
  ASSERT_TRUE(r.sides[1].boxes[8].has_value());
  EXPECT_GT(r.sides[1].boxes[8]->x1, 200.f);
  BoxesFile bf = read_boxes_file(out + "/boxes.json");
  check_boxes_against_video(bf, 12, 320, 240, out + "/boxes.json");
  auto kp = refine::read_keypoints_file(out + "/keypoints.json", 21);
  EXPECT_EQ(kp.tracks.size(), 2u);
  ASSERT_TRUE(std::filesystem::exists(out + "/detect.mp4"));
  VideoSource check(out + "/detect.mp4");
  EXPECT_EQ(check.frames(), 12);
  // No hands at all: empty tracks, files still written, no error.
  const std::string empty_dir = dir / "empty";
  std::filesystem::create_directories(empty_dir);
  cv::imwrite(empty_dir + "/0.png", cv::Mat(240, 320, CV_8UC3, cv::Scalar::all(0)));
  opt.video = false;
  r = detect_video(empty_dir, dir / "out2", m, opt);
  EXPECT_TRUE(r.sides.empty());
  EXPECT_TRUE(std::filesystem::exists(dir / "out2/boxes.json"));
  EXPECT_FALSE(std::filesystem::exists(dir / "out2/detect.mp4"));
}

namespace {

// A track's frames from handedness values (presence and palm score as given).
std::vector<FrameHands> one_track(const std::vector<float>& handedness, float presence = 0.95f, float palm = 0.9f) {
  std::vector<FrameHands> frames(handedness.size());
  for (size_t t = 0; t < handedness.size(); ++t) {
    TrackedHand h;
    h.track_id = 0;
    h.landmarks.handedness = handedness[t];
    h.landmarks.presence = presence;
    h.palm_score = palm;
    h.box = {0, 0, 10, 10};
    frames[t].hands = {h};
  }
  return frames;
}

}  // namespace

TEST(HandSides, FrameWeightIsConfidenceTimesPresenceAndPalm) {
  EXPECT_DOUBLE_EQ(side_weight(0.5, 1, 1), 0);
  EXPECT_DOUBLE_EQ(side_weight(1.0, 1, 1), 1);
  EXPECT_NEAR(side_weight(0.1, 0.8, 0.5), 0.8 * 0.8 * 0.5, 1e-12);
  EXPECT_NEAR(side_weight(0.9, 0.8, 0), 0.8 * 0.8, 1e-12);  // no palm score known: 1
  EXPECT_DOUBLE_EQ(side_weight(std::nan(""), 1, 1), 0);
}

// The EPIC-KITCHENS P28_101_4 pattern: the model says right at 0.97-0.76 on the track's
// first five frames, then weakly left for a long time. Every frame alike (the old rule) ends
// left; the side decided early stays right, since weak contrary frames are no evidence.
TEST(HandSides, DecidedEarlyAndKeptAgainstWeakContraryFrames) {
  std::vector<float> h = {0.97f, 0.93f, 0.88f, 0.82f, 0.76f};
  h.insert(h.end(), 60, 0.3f);
  const auto s = assign_sides(one_track(h));
  const TrackSide& t = s.at(0);
  EXPECT_FALSE(t.left);
  EXPECT_EQ(t.decided_at, 1);  // 0.94 and 0.86 times 0.855: 1.54 >= kSideDecide
  EXPECT_EQ(t.revisions, 0);
  EXPECT_LT(t.vote, 0);  // the whole track's weighted sum says left
  EXPECT_EQ(t.frames, 65);
}

TEST(HandSides, RevisedOnStrongSustainedEvidence) {
  // Three frames at 0.85 (w 0.6: decided right at the third), then confidently left (0.05,
  // w 0.77): the CUSUM reaches kSideRevise at the eighth such frame.
  std::vector<float> h(3, 0.85f);
  h.insert(h.end(), 7, 0.05f);
  auto s = assign_sides(one_track(h));
  EXPECT_FALSE(s.at(0).left);
  EXPECT_EQ(s.at(0).decided_at, 2);
  EXPECT_EQ(s.at(0).revisions, 0);  // 7 x 0.77 = 5.4 < 6
  h.push_back(0.05f);
  s = assign_sides(one_track(h));
  EXPECT_TRUE(s.at(0).left);
  EXPECT_EQ(s.at(0).revisions, 1);
  // The causal vote says when: at the eighth contrary frame, not before.
  SideVote v;
  for (size_t t = 0; t < h.size(); ++t) {
    v.add(h[t], side_weight(h[t], 0.95, 0.9));
    EXPECT_EQ(v.decided(), t >= 2) << t;
    EXPECT_EQ(v.left(), t >= 10) << t;
  }
}

TEST(HandSides, TransientConfidentFlipsDoNotRevise) {
  // Right, then ten times: three frames confidently left (occlusion, blur), five right.
  std::vector<float> h(4, 0.9f);
  for (int k = 0; k < 10; ++k) {
    h.insert(h.end(), 3, 0.03f);
    h.insert(h.end(), 5, 0.9f);
  }
  const auto s = assign_sides(one_track(h));
  EXPECT_FALSE(s.at(0).left);
  EXPECT_EQ(s.at(0).revisions, 0);
}

TEST(HandSides, WeakDetectionsWeighLess) {
  // Four frames left from a doubtful detection (presence 0.6, palm 0.55), two right from a sure
  // one: by the handedness alone left (4 x -0.4 + 2 x 0.3 < 0), weighted right.
  auto frames = one_track({0.1f, 0.1f, 0.1f, 0.1f}, 0.6f, 0.55f);
  for (auto& f : one_track({0.8f, 0.8f}, 0.98f, 0.98f)) frames.push_back(f);
  const auto s = assign_sides(frames);
  EXPECT_FALSE(s.at(0).left);
  EXPECT_GT(s.at(0).vote, 0);
  EXPECT_EQ(s.at(0).decided_at, -1);  // never sure enough: the sum's sign at the end
}

// The frame 8: palm detection runs beside a tracked hand (one hand of two allowed), its
// ROI differs enough from the tracked one to survive the association (IoU <= 0.5), and both
// crops find the same hand. Merged: one hand, the tracked id; never a one-frame track.
TEST(HandTracker, DuplicateOfATrackedHandIsMergedNotANewTrack) {
  for (const bool merge : {true, false}) {
    FakeModels m;
    TrackerOptions opt;
    if (!merge) opt.merge_iou = 2.f;  // off: MediaPipe's legacy graph
    HandTracker tr(m, opt);
    std::vector<FrameHands> frames;
    auto step = [&](float x) { frames.push_back(tr.process(frame_of({{x, 120, 40, kRed}}))); };
    step(100);
    ASSERT_EQ(frames[0].hands.size(), 1u);
    const int id = frames[0].hands[0].track_id;
    m.palm_scale = 1.8f;  // the palm ROI is 1.8x the size: IoU ~0.3 with the tracked one
    step(102);
    m.palm_scale = 1.f;
    for (int t = 2; t < 8; ++t) step(100.f + 2 * t);
    const FrameHands& f1 = frames[1];
    ASSERT_TRUE(f1.palm_ran);
    if (merge) {
      ASSERT_EQ(f1.hands.size(), 1u);
      EXPECT_EQ(f1.hands[0].track_id, id);
      EXPECT_FALSE(f1.hands[0].from_palm);
      ASSERT_EQ(f1.merged.size(), 1u);
      EXPECT_EQ(f1.merged[0].kept_track, id);
      EXPECT_EQ(f1.merged[0].dropped_track, -1);  // the new hand from the palm
      EXPECT_GT(f1.merged[0].iou, 0.8f);
    } else {
      EXPECT_EQ(f1.hands.size(), 2u);  // what the issue saw
    }
    const auto sides = assign_sides(frames);
    const auto tracks = side_tracks(frames, sides);
    if (merge) {
      EXPECT_EQ(sides.size(), 1u);
      ASSERT_EQ(tracks.size(), 1u);
      EXPECT_EQ(tracks[0].id, "right");
      for (size_t t = 0; t < frames.size(); ++t) EXPECT_EQ(tracks[0].track_ids[t], id) << t;
    } else {
      // The duplicate's track lasts one frame (the tracked ROIs merge in the association
      // next frame) and takes the other side.
      ASSERT_EQ(tracks.size(), 2u);
      int n = 0;
      for (const auto& b : tracks[1].boxes) n += b.has_value();
      EXPECT_EQ(n, 1);
    }
  }
}

// Two distinct hands side by side are never merged, even close: their boxes overlap little.
TEST(HandTracker, DistinctHandsCloseTogetherAreKept) {
  FakeModels m;
  HandTracker tr(m);
  const FrameHands f = tr.process(frame_of({{130, 120, 40, kRed}, {185, 120, 40, kBlue}}));
  EXPECT_EQ(f.hands.size(), 2u);
  EXPECT_TRUE(f.merged.empty());
}

TEST(RectAssociation, TrackedRectTakesTheScoreOfThePalmItReplaces) {
  NormRect a{0.3f, 0.3f, 0.2f, 0.2f, 0.f}, a2{0.31f, 0.3f, 0.2f, 0.2f, 0.5f}, b{0.7f, 0.7f, 0.2f, 0.2f, 0.f};
  auto out = associate_rects({a, b}, {{a2, 7, 0.6f}, {b, 8, 0.7f}}, 0.5f, {0.9f, 0.8f});
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].track_id, 7);
  EXPECT_FLOAT_EQ(out[0].palm_score, 0.9f);  // seen again by this frame's detector
  EXPECT_FLOAT_EQ(out[1].palm_score, 0.8f);
  out = associate_rects({}, {{a2, 7, 0.6f}});
  EXPECT_FLOAT_EQ(out[0].palm_score, 0.6f);  // no detection: its track's last
  out = associate_rects({a}, {}, 0.5f, {0.75f});
  EXPECT_EQ(out[0].track_id, -1);
  EXPECT_FLOAT_EQ(out[0].palm_score, 0.75f);
}
