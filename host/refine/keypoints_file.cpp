#include "host/refine/keypoints_file.h"

#include "host/json_text.h"
#include "model/io/array.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <sstream>

namespace haptic::refine {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw InputError(path + ": " + what);
}

std::string type_of(const nlohmann::json& v) {
  if (v.is_array()) return "a list of " + std::to_string(v.size());
  return std::string(v.type_name());
}

}  // namespace

KeypointsFile parse_keypoints_json(const std::string& text, const std::string& path, int K) {
  const nlohmann::json doc = parse_json_text(text, path);
  if (!doc.is_object() || !doc.contains("tracks"))
    fail(path, "expected an object {\"tracks\": {\"<track id>\": [frame, ...]}}, got " + type_of(doc) +
                   (doc.is_object() ? " without 'tracks'" : ""));
  const auto& tracks = doc["tracks"];
  if (!tracks.is_object())
    fail(path, "tracks: expected an object mapping track ids to per-frame keypoints, got " + type_of(tracks));

  KeypointsFile out;
  for (const auto& [id, frames] : tracks.items()) {
    const std::string tw = "tracks.\"" + id + "\"";
    if (!frames.is_array())
      fail(path, tw + ": expected a list with one entry (null or " + std::to_string(K) +
                     " points) per frame, got " + type_of(frames));
    TrackKeypoints t;
    t.frames = static_cast<int>(frames.size());
    t.K = K;
    t.xyc.assign(size_t(t.frames) * K * 3, 0.f);
    t.present.assign(size_t(t.frames), 0);
    for (int f = 0; f < t.frames; ++f) {
      const auto& fr = frames[size_t(f)];
      const std::string fw = tw + " frame " + std::to_string(f);
      if (fr.is_null()) continue;
      if (!fr.is_array() || fr.size() != size_t(K))
        fail(path, fw + ": expected null or a list of " + std::to_string(K) +
                       " points [x, y, confidence] (OpenPose order), got " + type_of(fr));
      t.present[size_t(f)] = 1;
      for (int k = 0; k < K; ++k) {
        const auto& p = fr[size_t(k)];
        if (p.is_null()) continue;
        const std::string pw = fw + " point " + std::to_string(k);
        if (!p.is_array() || p.size() != 3)
          fail(path, pw + ": expected null or [x, y, confidence] (3 numbers, pixels), got " + type_of(p));
        for (int c = 0; c < 3; ++c) {
          if (!p[size_t(c)].is_number())
            fail(path, pw + ": expected [x, y, confidence] as numbers, got " + type_of(p[size_t(c)]) +
                           " at position " + std::to_string(c));
          const double v = p[size_t(c)].get<double>();
          if (!std::isfinite(v)) fail(path, pw + ": values must be finite numbers");
          t.xyc[(size_t(f) * K + k) * 3 + c] = static_cast<float>(v);
        }
      }
    }
    out.tracks.emplace(id, std::move(t));
  }
  return out;
}

KeypointsFile read_keypoints_file(const std::string& path, int K) {
  std::ifstream f(path, std::ios::binary);
  if (!f) fail(path, "cannot open the keypoints file");
  std::stringstream ss;
  ss << f.rdbuf();
  if (f.bad()) fail(path, "cannot read the keypoints file");
  return parse_keypoints_json(ss.str(), path, K);
}

void check_keypoints_against_run(const KeypointsFile& kp, const std::map<std::string, int>& run_frames,
                                 const std::string& path) {
  for (const auto& [id, t] : kp.tracks) {
    auto it = run_frames.find(id);
    if (it == run_frames.end()) {
      std::string known;
      for (const auto& [rid, n] : run_frames) known += (known.empty() ? "" : ", ") + rid;
      fail(path, "tracks.\"" + id + "\": the run has no such track (it has: " + known + ")");
    }
    if (t.frames != it->second)
      fail(path, "tracks.\"" + id + "\": " + std::to_string(t.frames) + " frames, but the run's track has " +
                     std::to_string(it->second) + " (expected one entry per frame, null where none)");
  }
}

}  // namespace haptic::refine
