// The boxes file of `haptic run`: both spellings read correctly, and every bad input is one
// InputError that names the file and the line or field at fault.
#include "host/boxes_file.h"
#include "model/io/array.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

using namespace haptic;

namespace {

class BoxesFileTest : public testing::Test {
 protected:
  std::filesystem::path dir_;
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("haptic_boxes_" + std::to_string(::getpid()) + "_" +
            testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string write(const std::string& name, const std::string& text) {
    std::string p = (dir_ / name).string();
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }

  // Reads `text` as a boxes file (and checks it against a video when frames > 0) and expects
  // an InputError whose message holds the file name and every one of `parts`.
  void expect_error(const std::string& name, const std::string& text, std::vector<std::string> parts,
                    int64_t frames = 0, int width = 640, int height = 480) {
    std::string p = write(name, text);
    try {
      BoxesFile f = read_boxes_file(p);
      if (frames > 0) check_boxes_against_video(f, frames, width, height, p);
    } catch (const InputError& e) {
      std::string msg = e.what();
      EXPECT_NE(msg.find(p), std::string::npos) << "message does not name the file: " << msg;
      for (const auto& part : parts)
        EXPECT_NE(msg.find(part), std::string::npos) << "expected '" << part << "' in: " << msg;
      return;
    }
    ADD_FAILURE() << "no InputError for " << name << ":\n" << text;
  }
};

const char* kGoodJson = R"({
  "tracks": [
    {"id": "right", "side": "right", "boxes": [[10, 20, 110, 140], null, [12.5, 21, 111, 141]]},
    {"id": "h2", "side": "Left", "boxes": [null, [300, 200, 360, 250], [301, 201, 361, 251]]}
  ],
  "intrinsics": {"fx": 1000, "fy": 1001, "cx": 320, "cy": 240}
})";

}  // namespace

TEST_F(BoxesFileTest, ReadsJson) {
  BoxesFile f = read_boxes_file(write("b.json", kGoodJson));
  ASSERT_EQ(f.tracks.size(), 2u);
  EXPECT_FALSE(f.csv);
  EXPECT_EQ(f.tracks[0].id, "right");
  EXPECT_FALSE(f.tracks[0].left);
  EXPECT_TRUE(f.tracks[1].left);
  ASSERT_EQ(f.tracks[0].boxes.size(), 3u);
  EXPECT_FALSE(f.tracks[0].boxes[1].has_value());
  EXPECT_FLOAT_EQ(f.tracks[0].boxes[2]->x1, 12.5f);
  EXPECT_FLOAT_EQ(f.tracks[1].boxes[1]->y2, 250.f);
  ASSERT_TRUE(f.intrinsics.has_value());
  EXPECT_FLOAT_EQ(f.intrinsics->fx, 1000.f);
  EXPECT_FLOAT_EQ(f.intrinsics->fy, 1001.f);
  EXPECT_FLOAT_EQ(f.intrinsics->cy, 240.f);
  check_boxes_against_video(f, 3, 640, 480, "b.json");
}

TEST_F(BoxesFileTest, ReadsCsvWithAndWithoutHeader) {
  std::string body = "0,a,right,10,20,110,140\n2, a , right, 11,21,111,141\n\n# comment\n1,b,left,5,5,50,50\n";
  for (std::string header : {"", "frame,track,side,x1,y1,x2,y2\n"}) {
    BoxesFile f = read_boxes_file(write("b.csv", header + body));
    EXPECT_TRUE(f.csv);
    ASSERT_EQ(f.tracks.size(), 2u);
    EXPECT_EQ(f.tracks[0].id, "a");
    EXPECT_TRUE(f.tracks[1].left);
    ASSERT_EQ(f.tracks[0].csv_rows.size(), 2u);
    EXPECT_EQ(f.tracks[0].csv_rows[1].frame, 2);
    EXPECT_TRUE(f.tracks[0].boxes.empty());  // laid out once the video's length is known
    // Frames after a track's last line have no box.
    check_boxes_against_video(f, 5, 640, 480, "b.csv");
    ASSERT_EQ(f.tracks[0].boxes.size(), 5u);
    EXPECT_FALSE(f.tracks[0].boxes[1].has_value());
    EXPECT_FLOAT_EQ(f.tracks[0].boxes[2]->x2, 111.f);
    EXPECT_EQ(f.tracks[1].boxes.size(), 5u);
    EXPECT_FALSE(f.tracks[1].boxes[4].has_value());
    EXPECT_TRUE(f.tracks[1].boxes[1].has_value());
  }
}

TEST_F(BoxesFileTest, PartlyOutsideTheFrameIsAllowed) {
  BoxesFile f = read_boxes_file(write("b.json", R"({"tracks": [{"id": "r", "side": "right",
      "boxes": [[-50, -20, 30, 40], [600, 400, 700, 500]]}]})"));
  EXPECT_NO_THROW(check_boxes_against_video(f, 2, 640, 480, "b.json"));
}

TEST_F(BoxesFileTest, MissingAndEmptyFiles) {
  std::string missing = (dir_ / "nope.json").string();
  try {
    read_boxes_file(missing);
    ADD_FAILURE() << "no error for a missing file";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos);
  }
  expect_error("empty.json", "  \n", {"empty"});
}

TEST_F(BoxesFileTest, JsonErrors) {
  expect_error("syntax.json", "{\"tracks\": [\n  {\"id\": \"a\", ]\n}", {"malformed JSON", "line 2, column"});
  expect_error("truncated.json", "{\"tracks\": [{\"id\": \"a\"", {"malformed JSON", "line 1"});
  expect_error("notobj.json", "[1, 2]", {"expected a JSON object"});
  expect_error("notracks.json", "{}", {"tracks: missing"});
  expect_error("tracksnotarray.json", "{\"tracks\": 3}", {"tracks: expected an array"});
  expect_error("noid.json", R"({"tracks": [{"side": "left", "boxes": []}]})", {"tracks[0].id: missing"});
  expect_error("badid.json", R"({"tracks": [{"id": "../x", "side": "left", "boxes": []}]})",
               {"tracks[0].id", "'../x'"});
  expect_error("side.json", R"({"tracks": [{"id": "a", "side": "middle", "boxes": []}]})",
               {"tracks[0].side", "unknown side 'middle'"});
  expect_error("noside.json", R"({"tracks": [{"id": "a", "boxes": []}]})", {"tracks[0].side"});
  expect_error("noboxes.json", R"({"tracks": [{"id": "a", "side": "left"}]})", {"tracks[0].boxes"});
  expect_error("neg.json", R"({"tracks": [{"id": "a", "side": "left", "boxes": [null, [10, 10, 5, 20]]}]})",
               {"tracks[0].boxes[1]", "zero or negative size"});
  expect_error("zero.json", R"({"tracks": [{"id": "a", "side": "left", "boxes": [[10, 10, 20, 10]]}]})",
               {"tracks[0].boxes[0]", "zero or negative size"});
  expect_error("three.json", R"({"tracks": [{"id": "a", "side": "left", "boxes": [[1, 2, 3]]}]})",
               {"tracks[0].boxes[0]", "[x1, y1, x2, y2]"});
  expect_error("str.json", R"({"tracks": [{"id": "a", "side": "left", "boxes": [[1, 2, "3", 4]]}]})",
               {"tracks[0].boxes[0][2]", "expected a number"});
  expect_error("inf.json", R"({"tracks": [{"id": "a", "side": "left", "boxes": [[1e999, 2, 3, 4]]}]})",
               {"line 1, column 52", "'1e999'", "finite"});
  expect_error("dup.json", R"({"tracks": [{"id": "a", "side": "left", "boxes": []},
                                          {"id": "a", "side": "right", "boxes": []}]})",
               {"tracks[1].id", "duplicate track id 'a'"});
  expect_error("intr.json", R"({"tracks": [], "intrinsics": {"fy": 3, "cx": 1, "cy": 2}})",
               {"intrinsics.fx: missing"});
  expect_error("intrneg.json", R"({"tracks": [], "intrinsics": {"fx": -3, "cx": 1, "cy": 2}})",
               {"intrinsics.fx", "positive"});
  expect_error("intrnan.json", R"({"tracks": [], "intrinsics": {"fx": 3, "cx": "a", "cy": 2}})",
               {"intrinsics.cx", "expected a number"});
}

// A misspelt key used to be ignored, its value replaced by the default (issue 15: "intrinsic"
// ran with the default focal length): every level refuses unknown keys, naming the nearest.
TEST_F(BoxesFileTest, UnknownKeysAreRefusedWithTheNearestKnownOne) {
  expect_error("top.json", R"({"tracks": [], "intrinsic": {"fx": 3, "cx": 1, "cy": 2}})",
               {"unknown key \"intrinsic\"", "did you mean \"intrinsics\""});
  expect_error("top2.json", R"({"trakcs": []})", {"unknown key \"trakcs\"", "did you mean \"tracks\""});
  expect_error("track.json", R"({"tracks": [{"id": "a", "side": "left", "boxes": [], "sied": "x"}]})",
               {"tracks[0]", "unknown key \"sied\"", "did you mean \"side\""});
  expect_error("intr.json", R"({"tracks": [], "intrinsics": {"fx": 3, "cx": 1, "cy": 2, "fz": 4}})",
               {"intrinsics", "unknown key \"fz\"", "did you mean \"fx\""});
  // Far from every known key: listed, with no guess.
  expect_error("far.json", R"({"tracks": [], "zzzzzzzz": 1})", {"unknown key \"zzzzzzzz\"", "known: tracks, intrinsics"});
  expect_error("intrfy.json", R"({"tracks": [], "intrinsics": {"fx": 3, "fy": 0, "cx": 1, "cy": 2}})",
               {"intrinsics.fy", "positive"});
}

TEST_F(BoxesFileTest, JsonAgainstVideo) {
  const std::string three = R"({"tracks": [{"id": "a", "side": "left",
      "boxes": [[1, 2, 30, 40], null, [1, 2, 30, 40]]}]})";
  expect_error("count.json", three, {"tracks[0] ('a').boxes", "3 entries", "4 frames"}, 4);
  expect_error("count2.json", three, {"3 entries", "2 frames"}, 2);
  expect_error("outside.json", R"({"tracks": [{"id": "a", "side": "left",
      "boxes": [[1, 2, 30, 40], [650, 10, 700, 50]]}]})",
               {"tracks[0] ('a')", "frame 1", "entirely outside", "640x480"}, 2);
  expect_error("outside2.json", R"({"tracks": [{"id": "a", "side": "left",
      "boxes": [[-100, -80, -1, -2], [1, 2, 30, 40]]}]})", {"frame 0", "entirely outside"}, 2);
  expect_error("notracks.json", R"({"tracks": []})", {"no hand tracks"}, 2);
}

TEST_F(BoxesFileTest, CsvErrors) {
  expect_error("fields.csv", "0,a,right,1,2,3,4\n1,a,right,1,2,3\n", {"line 2", "7 fields", "got 6"});
  expect_error("header.csv", "frame,track,side,x1,y1\n", {"line 1", "header"});
  expect_error("frame.csv", "0,a,right,1,2,3,4\nx1,a,right,1,2,3,4\n", {"line 2, field frame", "'x1'"});
  expect_error("frame2.csv", "0,a,right,1,2,3,4\n1.5,a,right,1,2,3,4\n", {"line 2, field frame", "integer"});
  expect_error("negframe.csv", "0,a,right,1,2,3,4\n-1,a,right,1,2,3,4\n", {"line 2, field frame", "negative"});
  expect_error("side.csv", "frame,track,side,x1,y1,x2,y2\n0,a,up,1,2,3,4\n", {"line 2, field side", "unknown side 'up'"});
  expect_error("nan.csv", "0,a,right,nan,2,3,4\n", {"line 1, field x1", "finite"});
  expect_error("inf.csv", "0,a,right,1,2,inf,4\n", {"line 1, field x2", "finite"});
  expect_error("num.csv", "0,a,right,1,2,3,4q\n", {"line 1, field y2", "expected a number"});
  expect_error("size.csv", "0,a,right,1,2,3,4\n\n3,a,right,10,2,10,4\n", {"line 3", "zero or negative size"});
  expect_error("twoside.csv", "0,a,right,1,2,3,4\n1,a,left,1,2,3,4\n",
               {"line 2, field side", "track 'a' was right on line 1"});
  expect_error("dupframe.csv", "0,a,right,1,2,3,4\n0,a,right,1,2,3,4\n",
               {"line 2", "already has a box for frame 0", "line 1"});
  expect_error("badid.csv", "0,a/b,right,1,2,3,4\n", {"line 1, field track", "'a/b'"});
  expect_error("onlyheader.csv", "frame,track,side,x1,y1,x2,y2\n", {"no boxes"});
}

TEST_F(BoxesFileTest, CsvAgainstVideo) {
  expect_error("late.csv", "0,a,right,1,2,30,40\n7,a,right,1,2,30,40\n", {"line 2", "frame 7", "5 frames"}, 5);
  expect_error("outside.csv", "0,a,right,1,2,30,40\n1,a,right,1,500,30,540\n",
               {"line 2", "track 'a'", "frame 1", "entirely outside"}, 3);
}
