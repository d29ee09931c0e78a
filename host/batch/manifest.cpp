#include "host/batch/manifest.h"

#include "host/nearest_name.h"

#include "model/io/array.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace haptic {

namespace fs = std::filesystem;

namespace {

std::string resolve(const std::string& p, const std::string& base_dir) {
  const fs::path path(p);
  if (path.is_absolute() || base_dir.empty()) return path.lexically_normal().string();
  return (fs::path(base_dir) / path).lexically_normal().string();
}

std::string default_name(const std::string& video) {
  fs::path p = fs::path(video).lexically_normal();
  if (!p.has_filename()) p = p.parent_path();  // a folder of images given as "frames/"
  std::string s = p.stem().string();
  return s.empty() ? std::string("video") : s;
}

// The fields of one text line; InputError for an unclosed quote.
std::vector<std::string> split_fields(const std::string& line, const std::string& where) {
  std::vector<std::string> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i >= line.size() || line[i] == '#') break;
    std::string f;
    if (line[i] == '"') {
      ++i;
      bool closed = false;
      while (i < line.size()) {
        char ch = line[i++];
        if (ch == '"') {
          closed = true;
          break;
        }
        if (ch == '\\' && i < line.size() && (line[i] == '"' || line[i] == '\\')) ch = line[i++];
        f += ch;
      }
      if (!closed) throw InputError(where + ": a quoted field has no closing \"");
    } else {
      while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) f += line[i++];
    }
    out.push_back(std::move(f));
  }
  return out;
}

float parse_number(const std::string& s, const std::string& where, const char* field) {
  char* end = nullptr;
  const float v = std::strtof(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v))
    throw InputError(where + ": " + field + " '" + s + "' is not a number");
  return v;
}

void check_focal(const IntrinsicsFlags& k, const std::string& where) { check_intrinsics_flags(k, where + ": "); }

std::vector<ManifestEntry> parse_text(const std::string& text, const std::string& path,
                                      const std::string& base_dir) {
  std::vector<ManifestEntry> out;
  std::istringstream in(text);
  std::string line;
  int no = 0;
  while (std::getline(in, line)) {
    ++no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string where = path + ":" + std::to_string(no);
    auto f = split_fields(line, where);
    if (f.empty()) continue;
    if (f.size() != 1 && f.size() != 2 && f.size() != 3 && f.size() != 6 && f.size() != 7)
      throw InputError(where + ": expected `video [boxes|-] [name] [fx fy cx cy]` (1, 2, 3, 6 or 7 fields), found " +
                       std::to_string(f.size()));
    ManifestEntry e;
    e.where = where;
    e.video = resolve(f[0], base_dir);
    // No boxes (a lone video, or "-"): the hand tracker finds them.
    if (f.size() > 1 && f[1] != "-") e.boxes = resolve(f[1], base_dir);
    if (f.size() == 3 || f.size() == 7) e.name = f[2];
    if (f.size() >= 6) {
      const size_t k = f.size() - 4;
      e.intrinsics.fx = parse_number(f[k], where, "fx");
      e.intrinsics.fy = parse_number(f[k + 1], where, "fy");
      e.intrinsics.cx = parse_number(f[k + 2], where, "cx");
      e.intrinsics.cy = parse_number(f[k + 3], where, "cy");
      check_focal(e.intrinsics, where);
    }
    out.push_back(std::move(e));
  }
  return out;
}

std::string json_string(const nlohmann::json& o, const char* key, const std::string& where, bool required) {
  auto it = o.find(key);
  if (it == o.end()) {
    if (required) throw InputError(where + ": missing \"" + key + "\" (a path)");
    return {};
  }
  if (!it->is_string() || it->get<std::string>().empty())
    throw InputError(where + ": \"" + key + "\" must be a non-empty string");
  return it->get<std::string>();
}

// A camera field's value through the command line's own check of it (a number as its JSON
// text); InputError naming the entry and the field.
void check_camera_value(const CLI::Validator& check, std::string text, const std::string& where, const char* key) {
  if (std::string why = check(text); !why.empty()) throw InputError(where + ": \"" + key + "\": " + why);
}

std::string camera_word(const nlohmann::json& o, const char* key, const CLI::Validator& check,
                        const std::string& where) {
  const auto& v = o.at(key);
  if (!v.is_string()) throw InputError(where + ": \"" + key + "\" must be a string");
  check_camera_value(check, v.get<std::string>(), where, key);
  return v.get<std::string>();
}

double camera_number(const nlohmann::json& o, const char* key, const CLI::Validator& check,
                     const std::string& where) {
  const auto& v = o.at(key);
  if (!v.is_number()) throw InputError(where + ": \"" + key + "\" must be a number");
  check_camera_value(check, v.dump(), where, key);
  return v.get<double>();
}

// camera_poses (a path like boxes), its format, matching, t0 and scale, and camera_motion.
void read_camera_fields(const nlohmann::json& o, const std::string& where, const std::string& base_dir,
                        ManifestEntry& e) {
  CameraCli& c = e.camera;
  if (const std::string p = json_string(o, "camera_poses", where, false); !p.empty()) c.poses = resolve(p, base_dir);
  for (const char* key : {"camera_poses_format", "camera_poses_match", "camera_poses_t0", "camera_poses_scale"})
    if (o.contains(key) && c.poses.empty())
      throw InputError(where + ": \"" + key + "\" without \"camera_poses\" (it describes that file)");
  if (o.contains("camera_poses_format")) c.format = camera_word(o, "camera_poses_format", pose_format_check(), where);
  if (o.contains("camera_poses_match")) c.match = camera_word(o, "camera_poses_match", pose_match_check(), where);
  if (o.contains("camera_poses_t0")) c.t0 = camera_number(o, "camera_poses_t0", pose_t0_check(), where);
  if (o.contains("camera_poses_scale")) c.scale = camera_number(o, "camera_poses_scale", pose_scale_check(), where);
  if (o.contains("camera_motion")) {
    c.motion = camera_word(o, "camera_motion", camera_motion_check(), where);
    e.camera_motion_given = true;
  }
  if (!c.poses.empty() && c.motion == "estimate")
    throw InputError(where + ": \"camera_poses\" and \"camera_motion\": \"estimate\" exclude each other "
                     "(a video has one world frame: its pose file, or the rotation estimated from it)");
}

std::vector<ManifestEntry> parse_json(const std::string& text, const std::string& path,
                                      const std::string& base_dir) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(path + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.is_array()) throw InputError(path + ": expected a JSON list of {\"video\", \"boxes\", ...} objects");
  std::vector<ManifestEntry> out;
  for (size_t i = 0; i < j.size(); ++i) {
    const std::string where = path + ": [" + std::to_string(i) + "]";
    const auto& o = j[i];
    if (!o.is_object()) throw InputError(where + ": expected an object {\"video\", \"boxes\", ...}");
    static const std::vector<std::string> kFields = {
        "video", "boxes", "name", "intrinsics", "camera_poses", "camera_poses_format", "camera_poses_match",
        "camera_poses_t0", "camera_poses_scale", "camera_motion"};
    for (const auto& [key, v] : o.items())
      if (std::find(kFields.begin(), kFields.end(), key) == kFields.end())
        throw InputError(where + ": " + unknown_name_message("field", key, kFields));
    ManifestEntry e;
    e.where = where;
    e.video = resolve(json_string(o, "video", where, true), base_dir);
    if (const std::string b = json_string(o, "boxes", where, false); !b.empty()) e.boxes = resolve(b, base_dir);
    e.name = json_string(o, "name", where, false);
    if (auto it = o.find("intrinsics"); it != o.end()) {
      if (!it->is_object()) throw InputError(where + ".intrinsics: expected {\"fx\", \"fy\"?, \"cx\"?, \"cy\"?}");
      std::optional<float>* slot[4] = {&e.intrinsics.fx, &e.intrinsics.fy, &e.intrinsics.cx, &e.intrinsics.cy};
      const char* names[4] = {"fx", "fy", "cx", "cy"};
      for (const auto& [key, v] : it->items()) {
        int k = 0;
        while (k < 4 && key != names[k]) ++k;
        if (k == 4) throw InputError(where + ".intrinsics: " + unknown_name_message("field", key, {"fx", "fy", "cx", "cy"}));
        if (!v.is_number()) throw InputError(where + ".intrinsics." + key + ": expected a number");
        *slot[k] = v.get<float>();
      }
      check_focal(e.intrinsics, where + ".intrinsics");
    }
    read_camera_fields(o, where, base_dir, e);
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace

std::string bad_output_name(const std::string& name) {
  if (name.empty()) return "it is empty";
  if (name[0] == '.') return "it starts with '.' (reserved for the batch's own files)";
  for (char ch : name)
    if (ch == '/' || ch == '\\' || ch == '\0' || static_cast<unsigned char>(ch) < 32)
      return "it holds '/', '\\' or a control character";
  const auto starts = [&](const char* p) { return name.rfind(p, 0) == 0; };
  const bool json = name.size() >= 5 && name.compare(name.size() - 5, 5, ".json") == 0;
  if (json && (starts("summary") || starts("failures"))) return "it is the name of a batch report";
  return {};
}

std::vector<ManifestEntry> parse_manifest(const std::string& text, const std::string& path,
                                          const std::string& base_dir) {
  const size_t first = text.find_first_not_of(" \t\r\n");
  std::vector<ManifestEntry> out = first != std::string::npos && text[first] == '['
                                       ? parse_json(text, path, base_dir)
                                       : parse_text(text, path, base_dir);
  if (out.empty()) throw InputError(path + ": the manifest lists no videos");

  std::map<std::string, std::string> taken;  // name -> where it was given
  for (const auto& e : out) {
    if (e.name.empty()) continue;
    if (std::string why = bad_output_name(e.name); !why.empty())
      throw InputError(e.where + ": name '" + e.name + "' cannot be an output folder: " + why);
    auto [it, fresh] = taken.emplace(e.name, e.where);
    if (!fresh) throw InputError(e.where + ": name '" + e.name + "' is already used at " + it->second);
  }
  for (size_t i = 0; i < out.size(); ++i) {
    auto& e = out[i];
    e.index = int(i);
    if (!e.name.empty()) continue;
    std::string stem = default_name(e.video);
    if (!bad_output_name(stem).empty()) stem = "video";
    std::string name = stem;
    for (int k = 2; taken.count(name); ++k) name = stem + "-" + std::to_string(k);
    taken.emplace(name, e.where);
    e.name = name;
  }
  return out;
}

std::vector<ManifestEntry> read_manifest(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": cannot read the manifest");
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_manifest(ss.str(), path, fs::path(path).parent_path().string());
}

}  // namespace haptic
