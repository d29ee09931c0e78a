#include "host/metrics/eval_report.h"

#include "host/metrics/eval_files.h"
#include "model/io/array.h"

namespace haptic::metrics {

namespace {

double unit_scale(const std::string& units) {
  if (units == "mm") return 1000.0;
  if (units == "cm") return 100.0;
  if (units == "m") return 1.0;
  throw InputError("--units " + units + ": expected mm, cm or m");
}

nlohmann::ordered_json metric_json(const Summary& s) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (const auto& name : metric_order(true)) {
    auto it = s.means.find(name);
    if (it == s.means.end()) continue;
    j[name] = it->second ? nlohmann::ordered_json(*it->second) : nlohmann::ordered_json(nullptr);
  }
  return j;
}

}  // namespace

EvalReport evaluate_files(const std::string& pred, const std::string& gt, int64_t clip, const std::string& units) {
  if (clip < 2) throw InputError("--clip: clip length must be at least 2 frames, got " + std::to_string(clip));
  const double scale = unit_scale(units);
  std::vector<std::pair<std::string, TrackMetrics>> tracks;
  for (const TrackPair& pair : pair_tracks(pred, gt)) {
    const TrackData d = load_track(pair);
    tracks.emplace_back(pair.id, evaluate_track(d.pred, d.gt, {.clip_length = clip},
                                                d.pred_2d ? &*d.pred_2d : nullptr,
                                                d.gt_2d ? &*d.gt_2d : nullptr));
  }
  EvalReport r;
  r.units = units;
  r.clip = clip;
  std::vector<const TrackMetrics*> all;
  for (const auto& [id, m] : tracks) {
    all.push_back(&m);
    r.tracks.emplace_back(id, summarize({&m}, scale));
    r.with_pck = r.with_pck || m.has_pck;
  }
  r.overall = summarize(all, scale);
  return r;
}

nlohmann::ordered_json eval_json(const EvalReport& r) {
  nlohmann::ordered_json j;
  j["units"] = r.units;
  j["clip_length"] = r.clip;
  j["clips"] = r.overall.clips;
  j["skipped_clips"] = r.overall.skipped_clips;
  j["overall"] = metric_json(r.overall);
  j["tracks"] = nlohmann::ordered_json::object();
  for (const auto& [id, s] : r.tracks) {
    nlohmann::ordered_json t = metric_json(s);
    t["clips"] = s.clips;
    t["skipped_clips"] = s.skipped_clips;
    j["tracks"][id] = std::move(t);
  }
  return j;
}

}  // namespace haptic::metrics
