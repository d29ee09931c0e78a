// `haptic eval`: trajectory metrics (SPEC §7) of `haptic run` outputs against ground truth.
#include "host/command.h"
#include "host/metrics/eval_report.h"
#include "model/io/array.h"
#include "model/io/atomic_file.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace haptic {
namespace {

namespace hm = metrics;

const char* kFooter = R"(Inputs:
  --pred  a `haptic run` <track>.npz (uses 'joints' (T,21,3), 'valid' (T,) and, for PCK,
          'keypoints_2d' (T,21,2)) or a run folder: every <track>.npz in it.
  --gt    an npz with 'joints' (T,21,3) in camera space, metres; optional 'valid' (T,);
          optional 'keypoints_2d' (T,21,2 or 3 with a confidence) and 'boxes' (T,4) x1,y1,x2,y2
          for PCK; or a folder of <track>.npz matched to the predictions by track id.
Metrics, per clip of --clip frames, over frames valid in both files:
  GA-MPJPE  mean joint error after one similarity (scale, rotation, translation; Umeyama)
            fitted on all joints of all frames of the clip;
  FA-MPJPE  the same, fitted on the joints of the clip's first valid frame;
  PA-MPJPE  per frame, after a similarity fitted on that frame;
  ACC-NORM  mean |a_pred - a_true|, a = x[t-1] - 2x[t] + x[t+1] (per frame squared) on the
            GA-aligned prediction, over frames t whose three frames are all valid;
  PCK@a     fraction of labelled 2D keypoints closer than a * the longest side of the ground-
            truth box (only when the ground truth has keypoints_2d and boxes).
Clips: a sequence shorter than --clip frames is one clip; the last clip holds the remaining
frames if at least 2, else that frame joins the previous clip. A clip with fewer than 2 valid
frames is skipped and counted.
Aggregation: a track's value is the mean over its clips; "overall" is the mean over all clips
of all tracks (every clip weighs the same, so longer tracks weigh more). A metric undefined for
a clip (ACC-NORM without three consecutive valid frames, PCK without labelled points) is left
out of that mean; where no clip defines it the value is null in JSON and '-' in the table.
Lengths are in --units (ACC-NORM in units per frame squared); PCK is a fraction in [0, 1].
)";

std::string cell(const std::optional<double>& v, bool fraction) {
  if (!v) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, fraction ? "%.4f" : "%.3f", *v);
  return buf;
}

void print_table(const std::vector<std::pair<std::string, hm::Summary>>& rows, bool with_pck,
                 const std::string& units) {
  const std::vector<std::string> names = hm::metric_order(with_pck);
  size_t id_width = 7;
  for (const auto& [id, s] : rows) id_width = std::max(id_width, id.size());
  std::printf("%-*s %6s %8s", int(id_width), "track", "clips", "skipped");
  for (const auto& n : names) std::printf(" %10s", n.c_str());
  std::printf("\n");
  for (const auto& [id, s] : rows) {
    std::printf("%-*s %6lld %8lld", int(id_width), id.c_str(), (long long)s.clips, (long long)s.skipped_clips);
    for (const auto& n : names) {
      auto it = s.means.find(n);
      std::printf(" %10s", cell(it == s.means.end() ? std::nullopt : it->second, n.rfind("PCK@", 0) == 0).c_str());
    }
    std::printf("\n");
  }
  std::printf("lengths in %s, ACC-NORM in %s/frame^2, PCK as a fraction\n", units.c_str(), units.c_str());
}

void run_eval(const std::string& pred, const std::string& gt, int64_t clip, const std::string& units,
              const std::string& json_path) {
  const hm::EvalReport r = hm::evaluate_files(pred, gt, clip, units);
  std::vector<std::pair<std::string, hm::Summary>> rows = r.tracks;
  rows.emplace_back("overall", r.overall);
  print_table(rows, r.with_pck, units);
  if (json_path.empty()) return;
  const std::string text = hm::eval_json(r).dump(2) + "\n";
  write_bytes_atomic(json_path, text.data(), text.size());
}

const Command kEval("eval", [](CLI::App& app) {
  auto* cmd = app.add_subcommand("eval", "Trajectory metrics (GA/FA/PA-MPJPE, ACC-NORM, PCK) against ground truth");
  cmd->footer(kFooter);
  struct Opts {
    std::string pred, gt, units = "mm", json;
    int64_t clip = 60;
  };
  auto o = std::make_shared<Opts>();
  cmd->add_option("--pred", o->pred, "prediction: <track>.npz of `haptic run`, or its output folder")->required();
  cmd->add_option("--gt", o->gt, "ground truth: npz with 'joints' (T,21,3) metres, or a folder of <track>.npz")->required();
  cmd->add_option("--clip", o->clip, "clip length in frames")->capture_default_str();
  cmd->add_option("--units", o->units, "length units of the report")
      ->check(CLI::IsMember({"mm", "cm", "m"}))
      ->capture_default_str();
  cmd->add_option("--json", o->json, "also write the numbers as JSON to this file");
  cmd->callback([o] { run_eval(o->pred, o->gt, o->clip, o->units, o->json); });
});

}  // namespace
}  // namespace haptic
