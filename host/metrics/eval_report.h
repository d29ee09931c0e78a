#pragma once
// `haptic eval`'s numbers, shared by the command (table and --json) and the library
// (haptic_vk::evaluate): every track of --pred paired with its ground truth, scored per clip
// (SPEC §7), summarised per track and overall.
#include "host/metrics/trajectory_metrics.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace haptic::metrics {

struct EvalReport {
  std::string units;  // "mm", "cm" or "m"
  int64_t clip = 0;
  std::vector<std::pair<std::string, Summary>> tracks;  // per track id, in pairing order
  Summary overall;
  bool with_pck = false;
};

// `pred` and `gt`: files or folders as `haptic eval --pred/--gt` take them. InputError for a
// clip length under 2 (naming --clip), units other than mm/cm/m, and whatever the files lack.
EvalReport evaluate_files(const std::string& pred, const std::string& gt, int64_t clip, const std::string& units);

// The document `haptic eval --json` writes: units, clip_length, clips, skipped_clips,
// overall {metric: value|null}, tracks {id: {metrics..., clips, skipped_clips}}.
nlohmann::ordered_json eval_json(const EvalReport& r);

}  // namespace haptic::metrics
