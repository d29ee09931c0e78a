#pragma once
// The batch's reports in DIR: summary.json and failures.json for a whole-manifest run, or
// summary.shard-I-of-N.json and failures.shard-I-of-N.json for a shard; `haptic batch --merge`
// gathers the shard reports into summary.json and failures.json.
//
// failures.json: [{"name", "video", "boxes", "camera", "where" (manifest line), "error"}, ...]
// summary.json: the shard, device and options; video counts (done now, complete from an earlier
// run, failed); frames computed; wall seconds and thread-seconds per stage (decode, preprocess,
// device, write) with the frames/s of each; one entry per video (its camera source among them:
// "none", "poses: FILE" or "estimate").
#include "host/batch/batch_runner.h"
#include "host/batch/shard.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace haptic {

struct BatchContext {
  std::string manifest, out;
  Shard shard;
  int jobs = 0, max_clips = 0;
  nlohmann::json extra;  // weights, hand model, backend
};

nlohmann::json batch_summary(const BatchResult& r, const BatchContext& c);
nlohmann::json batch_failures(const BatchResult& r);

// Writes both files (each whole or not at all); returns the summary's path.
std::string write_batch_reports(const BatchResult& r, const BatchContext& c);

struct MergedReport {
  nlohmann::json summary, failures;
  std::vector<std::string> problems;  // missing shards, incomplete videos
};

// Every shard's reports in `out` into one; with `manifest` entries, also the videos that have
// no complete output folder. InputError when there is nothing to merge or the shard counts
// disagree. Writes summary.json and failures.json into `out`.
MergedReport merge_batch_reports(const std::string& out, const std::vector<ManifestEntry>* manifest);

// A few lines for the terminal.
std::string describe_summary(const nlohmann::json& summary);

}  // namespace haptic
