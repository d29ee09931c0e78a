#include "host/detect/detect_outputs.h"

#include "model/io/atomic_file.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

namespace haptic::detect {

namespace {

// Pixels to a thousandth: finer than any detector, and short in the text.
double px(float v) { return std::round(double(v) * 1000.0) / 1000.0; }

std::string dump(const nlohmann::ordered_json& j) { return j.dump() + "\n"; }

}  // namespace

std::vector<SideTrack> side_tracks(const std::vector<FrameHands>& frames,
                                   const std::map<int, TrackSide>& sides) {
  const size_t T = frames.size();
  int lanes = 0;
  for (const auto& [id, s] : sides) lanes = std::max(lanes, s.lane + 1);
  std::vector<SideTrack> out;
  // right, left, right_1, left_1, ...: lane 0 is the official demo's one track per side.
  for (int lane = 0; lane < lanes; ++lane)
    for (bool left : {false, true}) {
      SideTrack st;
      st.id = output_track_id(left, lane);
      st.left = left;
      st.boxes.assign(T, std::nullopt);
      st.track_ids.assign(T, -1);
      st.keypoints.assign(T * kLandmarks * 3, 0.f);
      bool any = false;
      for (size_t t = 0; t < T; ++t) {
        for (const TrackedHand& h : frames[t].hands) {
          auto it = sides.find(h.track_id);
          if (it == sides.end() || it->second.left != left || it->second.lane != lane) continue;
          // assign_sides guarantees one track per output track per frame; a second would be a bug there.
          if (st.track_ids[t] >= 0)
            throw std::logic_error("side_tracks: tracks " + std::to_string(st.track_ids[t]) + " and " +
                                   std::to_string(h.track_id) + " both " + st.id + " in frame " +
                                   std::to_string(t));
          st.track_ids[t] = h.track_id;
          if (h.box.x2 > h.box.x1 && h.box.y2 > h.box.y1)
            st.boxes[t] = Box{h.box.x1, h.box.y1, h.box.x2, h.box.y2};
          for (int k = 0; k < kLandmarks; ++k) {
            float* p = &st.keypoints[(t * kLandmarks + k) * 3];
            p[0] = h.pixels[2 * k];
            p[1] = h.pixels[2 * k + 1];
            p[2] = h.landmarks.presence;
          }
          any = true;
        }
      }
      if (any) out.push_back(std::move(st));
    }
  return out;
}

BoxesFile to_boxes_file(const std::vector<SideTrack>& tracks) {
  BoxesFile f;
  for (const SideTrack& st : tracks) {
    Track t;
    t.id = st.id;
    t.left = st.left;
    t.boxes = st.boxes;
    f.tracks.push_back(std::move(t));
  }
  return f;
}

nlohmann::ordered_json boxes_json(const std::vector<SideTrack>& tracks) {
  nlohmann::ordered_json doc;
  doc["tracks"] = nlohmann::ordered_json::array();
  for (const SideTrack& st : tracks) {
    nlohmann::ordered_json t;
    t["id"] = st.id;
    t["side"] = st.left ? "left" : "right";
    t["boxes"] = nlohmann::ordered_json::array();
    for (const auto& b : st.boxes)
      t["boxes"].push_back(b ? nlohmann::ordered_json::array({px(b->x1), px(b->y1), px(b->x2), px(b->y2)})
                             : nlohmann::ordered_json(nullptr));
    doc["tracks"].push_back(std::move(t));
  }
  return doc;
}

nlohmann::ordered_json keypoints_json(const std::vector<SideTrack>& tracks) {
  nlohmann::ordered_json doc;
  doc["tracks"] = nlohmann::ordered_json::object();
  for (const SideTrack& st : tracks) {
    nlohmann::ordered_json frames = nlohmann::ordered_json::array();
    for (size_t t = 0; t < st.track_ids.size(); ++t) {
      if (st.track_ids[t] < 0) {
        frames.push_back(nullptr);
        continue;
      }
      nlohmann::ordered_json pts = nlohmann::ordered_json::array();
      for (int k = 0; k < kLandmarks; ++k) {
        const float* p = &st.keypoints[(t * kLandmarks + k) * 3];
        pts.push_back({px(p[0]), px(p[1]), std::round(double(p[2]) * 1e6) / 1e6});
      }
      frames.push_back(std::move(pts));
    }
    doc["tracks"][st.id] = std::move(frames);
  }
  return doc;
}

void write_detect_files(const std::string& dir, const std::vector<SideTrack>& tracks) {
  const std::filesystem::path d(dir);
  const std::string boxes = dump(boxes_json(tracks)), kp = dump(keypoints_json(tracks));
  write_bytes_atomic((d / "boxes.json").string(), boxes.data(), boxes.size());
  write_bytes_atomic((d / "keypoints.json").string(), kp.data(), kp.size());
}

}  // namespace haptic::detect
