#pragma once
// The boxes file of `haptic run` (SPEC §5): per hand track, one tight box per frame or none,
// and optionally the camera intrinsics. Two spellings: JSON
//   {"tracks": [{"id", "side", "boxes": [[x1,y1,x2,y2] | null, ...]}], "intrinsics": {...}}
// and CSV lines `frame,track,side,x1,y1,x2,y2` (a header line is optional; frames without a line
// have no box). Every error is an InputError naming the file and the line or field.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace haptic {

// Pixels, x to the right, y down; x2 > x1 and y2 > y1.
struct Box {
  float x1 = 0, y1 = 0, x2 = 0, y2 = 0;
};

struct Intrinsics {
  float fx = 0, fy = 0, cx = 0, cy = 0;
};

// One line of a CSV boxes file.
struct CsvBox {
  int64_t frame = 0;
  Box box;
  int line = 0;
};

struct Track {
  std::string id;
  bool left = false;
  // One per frame. A CSV track names only the frames that have a box, so it is laid out here by
  // check_boxes_against_video once the video's length is known (a short file naming a large
  // frame would otherwise allocate for every frame before it); until then it is empty.
  std::vector<std::optional<Box>> boxes;
  // Where each box came from, so later checks can point at it: the CSV line (0 where no box),
  // empty for JSON (whose messages name the field instead).
  std::vector<int> csv_lines;
  std::vector<CsvBox> csv_rows;  // CSV only: the track's lines in frame order
};

struct BoxesFile {
  bool csv = false;
  std::vector<Track> tracks;
  std::optional<Intrinsics> intrinsics;
};

// Reads either spelling: a file whose first non-blank character is '{' is JSON, else CSV.
// `path` names the file in every message.
BoxesFile read_boxes_file(const std::string& path);
BoxesFile parse_boxes_json(const std::string& text, const std::string& path);
BoxesFile parse_boxes_csv(const std::string& text, const std::string& path);

// Checks the boxes against the video: each JSON track has exactly `frames` entries (a CSV track
// lays its rows out over `frames`, and names no frame past the end), and no box lies entirely outside
// the width x height frame (partly outside is fine: the crop pads with zeros).
void check_boxes_against_video(BoxesFile& boxes, int64_t frames, int width, int height,
                               const std::string& path);

}  // namespace haptic
