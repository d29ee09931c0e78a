#include "host/boxes_file.h"

#include "host/json_text.h"
#include "host/nearest_name.h"
#include "model/io/array.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

namespace haptic {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw InputError(path + ": " + what);
}

std::string num(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", double(v));
  return buf;
}

std::string box_str(const Box& b) {
  return "[" + num(b.x1) + ", " + num(b.y1) + ", " + num(b.x2) + ", " + num(b.y2) + "]";
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string trim(const std::string& s) {
  size_t b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  size_t e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

// Track ids become output file names (<id>.json, ...), so they must not reach outside --out.
void check_track_id(const std::string& id, const std::string& path, const std::string& where) {
  bool ok = !id.empty() && id.size() <= 128 && id[0] != '.';
  for (char c : id)
    ok = ok && (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.');
  if (!ok)
    fail(path, where + ": track id '" + id +
                   "' must be 1-128 characters of letters, digits, '_', '-', '.', not starting "
                   "with '.' (it names the output files)");
}

bool parse_side(const std::string& s, bool& left) {
  std::string l = lower(s);
  if (l == "left") return left = true, true;
  if (l == "right") return left = false, true;
  return false;
}

void check_box(const Box& b, const std::string& path, const std::string& where) {
  for (float v : {b.x1, b.y1, b.x2, b.y2})
    if (!std::isfinite(v)) fail(path, where + ": box coordinates must be finite numbers");
  if (!(b.x2 > b.x1) || !(b.y2 > b.y1))
    fail(path, where + ": box " + box_str(b) +
                   " has zero or negative size (expected x2 > x1 and y2 > y1)");
}

float json_number(const nlohmann::json& j, const std::string& path, const std::string& where) {
  if (!j.is_number()) fail(path, where + ": expected a number, got " + std::string(j.type_name()));
  double v = j.get<double>();
  if (!std::isfinite(v) || std::fabs(v) > 3.0e38)
    fail(path, where + ": expected a finite number");
  return static_cast<float>(v);
}

// A misspelt key would otherwise be ignored and its value silently replaced by the default
// ("intrinsic" for "intrinsics" ran with the default focal length, issue 15).
void refuse_unknown_keys(const nlohmann::json& j, const std::vector<std::string>& known,
                         const std::string& path, const std::string& where) {
  for (const auto& [key, v] : j.items())
    if (std::find(known.begin(), known.end(), key) == known.end())
      fail(path, (where.empty() ? "" : where + ": ") + unknown_name_message("key", key, known));
}

Intrinsics json_intrinsics(const nlohmann::json& j, const std::string& path) {
  if (!j.is_object()) fail(path, "intrinsics: expected an object {\"fx\", \"fy\", \"cx\", \"cy\"}");
  refuse_unknown_keys(j, {"fx", "fy", "cx", "cy"}, path, "intrinsics");
  auto get = [&](const char* key, bool required, float fallback) {
    if (!j.contains(key)) {
      if (required) fail(path, std::string("intrinsics.") + key + ": missing");
      return fallback;
    }
    return json_number(j[key], path, std::string("intrinsics.") + key);
  };
  Intrinsics k;
  k.fx = get("fx", true, 0);
  k.fy = get("fy", false, k.fx);  // the official code uses fx for both axes (SPEC §4)
  k.cx = get("cx", true, 0);
  k.cy = get("cy", true, 0);
  if (!(k.fx > 0)) fail(path, "intrinsics.fx: expected a positive focal length in pixels");
  if (!(k.fy > 0)) fail(path, "intrinsics.fy: expected a positive focal length in pixels");
  return k;
}

}  // namespace

BoxesFile parse_boxes_json(const std::string& text, const std::string& path) {
  const nlohmann::json doc = parse_json_text(text, path);
  if (!doc.is_object()) fail(path, "expected a JSON object with a \"tracks\" array");
  refuse_unknown_keys(doc, {"tracks", "intrinsics"}, path, "");
  if (!doc.contains("tracks")) fail(path, "tracks: missing (expected an array of tracks)");
  const auto& tracks = doc["tracks"];
  if (!tracks.is_array()) fail(path, "tracks: expected an array");

  BoxesFile out;
  std::map<std::string, size_t> seen;
  for (size_t i = 0; i < tracks.size(); ++i) {
    const auto& t = tracks[i];
    std::string where = "tracks[" + std::to_string(i) + "]";
    if (!t.is_object()) fail(path, where + ": expected an object {\"id\", \"side\", \"boxes\"}");
    refuse_unknown_keys(t, {"id", "side", "boxes"}, path, where);
    Track track;
    if (!t.contains("id")) fail(path, where + ".id: missing");
    if (t["id"].is_string()) track.id = t["id"].get<std::string>();
    else if (t["id"].is_number_integer()) track.id = std::to_string(t["id"].get<int64_t>());
    else fail(path, where + ".id: expected a string");
    check_track_id(track.id, path, where + ".id");
    if (seen.count(track.id))
      fail(path, where + ".id: duplicate track id '" + track.id + "' (also tracks[" +
                     std::to_string(seen[track.id]) + "])");
    seen[track.id] = i;
    if (!t.contains("side") || !t["side"].is_string())
      fail(path, where + ".side: expected \"left\" or \"right\"");
    if (!parse_side(t["side"].get<std::string>(), track.left))
      fail(path, where + ".side: unknown side '" + t["side"].get<std::string>() +
                     "' (expected \"left\" or \"right\")");
    if (!t.contains("boxes") || !t["boxes"].is_array())
      fail(path, where + ".boxes: expected an array with one [x1, y1, x2, y2] or null per frame");
    const auto& boxes = t["boxes"];
    track.boxes.reserve(boxes.size());
    for (size_t f = 0; f < boxes.size(); ++f) {
      std::string bw = where + ".boxes[" + std::to_string(f) + "]";
      const auto& b = boxes[f];
      if (b.is_null()) {
        track.boxes.emplace_back();
        continue;
      }
      if (!b.is_array() || b.size() != 4)
        fail(path, bw + ": expected [x1, y1, x2, y2] or null");
      Box box{json_number(b[0], path, bw + "[0]"), json_number(b[1], path, bw + "[1]"),
              json_number(b[2], path, bw + "[2]"), json_number(b[3], path, bw + "[3]")};
      check_box(box, path, bw);
      track.boxes.push_back(box);
    }
    out.tracks.push_back(std::move(track));
  }
  if (doc.contains("intrinsics") && !doc["intrinsics"].is_null())
    out.intrinsics = json_intrinsics(doc["intrinsics"], path);
  return out;
}

namespace {

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> f;
  std::string cur;
  for (char c : line) {
    if (c == ',') f.push_back(trim(cur)), cur.clear();
    else cur += c;
  }
  f.push_back(trim(cur));
  return f;
}

// A frame index beyond any video (4M frames are over 38 hours of 30 fps video) is a typo.
constexpr int64_t kMaxFrameIndex = int64_t{1} << 22;

bool parse_int(const std::string& s, int64_t& v) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  long long x = std::strtoll(s.c_str(), &end, 10);
  if (errno != 0 || *end != '\0') return false;
  v = x;
  return true;
}

bool parse_float(const std::string& s, float& v) {
  if (s.empty()) return false;
  char* end = nullptr;
  double x = std::strtod(s.c_str(), &end);
  if (*end != '\0') return false;
  v = static_cast<float>(x);
  return true;
}

}  // namespace

BoxesFile parse_boxes_csv(const std::string& text, const std::string& path) {
  BoxesFile out;
  out.csv = true;
  std::map<std::string, size_t> index;  // track id -> position in out.tracks
  std::vector<std::map<int64_t, CsvBox>> rows;  // per track, by frame
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  bool first = true;
  static const char* names[] = {"frame", "track", "side", "x1", "y1", "x2", "y2"};
  while (std::getline(in, line)) {
    ++lineno;
    std::string body = trim(line);
    if (body.empty() || body[0] == '#') continue;
    auto f = split_csv(body);
    std::string where = "line " + std::to_string(lineno);
    int64_t frame = 0;
    if (first) {
      first = false;
      // A first line whose frame field is not a number is the header.
      if (!parse_int(f[0], frame)) {
        if (f.size() != 7 || lower(f[0]) != "frame")
          fail(path, where + ": expected the header 'frame,track,side,x1,y1,x2,y2' or a data line");
        continue;
      }
    }
    if (f.size() != 7)
      fail(path, where + ": expected 7 fields 'frame,track,side,x1,y1,x2,y2', got " +
                     std::to_string(f.size()));
    if (!parse_int(f[0], frame)) fail(path, where + ", field frame: expected an integer, got '" + f[0] + "'");
    if (frame < 0) fail(path, where + ", field frame: negative frame index " + f[0]);
    if (frame >= kMaxFrameIndex)
      fail(path, where + ", field frame: frame index " + f[0] + " is implausibly large (at most " +
                     std::to_string(kMaxFrameIndex - 1) + ")");
    const std::string& id = f[1];
    check_track_id(id, path, where + ", field track");
    bool left = false;
    if (!parse_side(f[2], left))
      fail(path, where + ", field side: unknown side '" + f[2] + "' (expected left or right)");
    float v[4];
    for (int k = 0; k < 4; ++k) {
      if (!parse_float(f[3 + k], v[k]))
        fail(path, where + ", field " + names[3 + k] + ": expected a number, got '" + f[3 + k] + "'");
      if (!std::isfinite(v[k]))
        fail(path, where + ", field " + names[3 + k] + ": expected a finite number, got '" + f[3 + k] + "'");
    }
    Box box{v[0], v[1], v[2], v[3]};
    check_box(box, path, where);

    auto it = index.find(id);
    if (it == index.end()) {
      it = index.emplace(id, out.tracks.size()).first;
      Track t;
      t.id = id;
      t.left = left;
      out.tracks.push_back(std::move(t));
      rows.emplace_back();
    }
    Track& t = out.tracks[it->second];
    auto& track_rows = rows[it->second];
    if (t.left != left)
      fail(path, where + ", field side: track '" + id + "' was " + (t.left ? "left" : "right") +
                     " on line " + std::to_string(track_rows.begin()->second.line) + " and is now " +
                     (left ? "left" : "right"));
    auto [row, added] = track_rows.emplace(frame, CsvBox{frame, box, lineno});
    if (!added)
      fail(path, where + ": track '" + id + "' already has a box for frame " + f[0] + " (line " +
                     std::to_string(row->second.line) + ")");
  }
  for (size_t i = 0; i < out.tracks.size(); ++i)
    for (const auto& [frame, r] : rows[i]) out.tracks[i].csv_rows.push_back(r);
  if (out.tracks.empty()) fail(path, "no boxes (expected lines 'frame,track,side,x1,y1,x2,y2')");
  return out;
}

BoxesFile read_boxes_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) fail(path, "cannot open the boxes file");
  std::stringstream ss;
  ss << f.rdbuf();
  if (f.bad()) fail(path, "cannot read the boxes file");
  std::string text = ss.str();
  size_t first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) fail(path, "the boxes file is empty");
  if (text[first] == '{' || text[first] == '[') return parse_boxes_json(text, path);
  return parse_boxes_csv(text, path);
}

void check_boxes_against_video(BoxesFile& file, int64_t frames, int width, int height,
                               const std::string& path) {
  if (file.tracks.empty()) fail(path, "tracks: no hand tracks");
  for (size_t i = 0; i < file.tracks.size(); ++i) {
    Track& t = file.tracks[i];
    std::string name = "track '" + t.id + "'";
    if (!file.csv) name = "tracks[" + std::to_string(i) + "] ('" + t.id + "')";
    int64_t n = static_cast<int64_t>(t.boxes.size());
    if (file.csv) {
      if (!t.csv_rows.empty() && t.csv_rows.back().frame >= frames) {
        const CsvBox& last = t.csv_rows.back();
        fail(path, "line " + std::to_string(last.line) + ": " + name + " has a box for frame " +
                       std::to_string(last.frame) + " but the video has " + std::to_string(frames) +
                       " frames (0.." + std::to_string(frames - 1) + ")");
      }
      t.boxes.assign(frames, std::nullopt);
      t.csv_lines.assign(frames, 0);
      for (const CsvBox& r : t.csv_rows) t.boxes[r.frame] = r.box, t.csv_lines[r.frame] = r.line;
    } else if (n != frames) {
      fail(path, name + ".boxes: has " + std::to_string(n) + " entries but the video has " +
                     std::to_string(frames) + " frames (one box or null per frame expected)");
    }
    for (int64_t f = 0; f < frames; ++f) {
      if (!t.boxes[f]) continue;
      const Box& b = *t.boxes[f];
      if (b.x2 <= 0 || b.y2 <= 0 || b.x1 >= width || b.y1 >= height) {
        std::string at = file.csv ? "line " + std::to_string(t.csv_lines[f]) + ": " : "";
        fail(path, at + name + ", frame " + std::to_string(f) + ": box " + box_str(b) +
                       " lies entirely outside the " + std::to_string(width) + "x" +
                       std::to_string(height) + " frame");
      }
    }
  }
}

}  // namespace haptic
