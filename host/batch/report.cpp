#include "host/batch/report.h"

#include "host/batch/instance_id.h"
#include "host/batch/video_dir.h"
#include "host/outputs/track_files.h"
#include "model/io/array.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

namespace haptic {

namespace fs = std::filesystem;

namespace {

double per_second(double frames, double seconds) { return seconds > 0 ? frames / seconds : 0.0; }

nlohmann::json read_json(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  if (!f) throw InputError(p.string() + ": cannot read the report");
  std::stringstream ss;
  ss << f.rdbuf();
  try {
    return nlohmann::json::parse(ss.str());
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(p.string() + ": not valid JSON (" + e.what() + ")");
  }
}

void write_json(const fs::path& p, const nlohmann::json& j) {
  if (p.filename().string().rfind("summary", 0) == 0) {
    write_summary_json(p.string(), j);
    return;
  }
  const std::string tmp = p.string() + ".tmp." + unique_name_part();
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f << j.dump(2) << "\n";
    if (!f) throw InputError(tmp + ": cannot write the report");
  }
  std::error_code ec;
  fs::rename(tmp, p, ec);
  if (ec) throw InputError(p.string() + ": cannot write the report: " + ec.message());
}

// Several processes that finish on one folder (two instances of a shard) write its reports one
// at a time: each reads what the one before wrote and adds to it, under an flock on
// DIR/.reports.lock (removed by its holder while held, as the video locks are).
class ReportsLock {
 public:
  explicit ReportsLock(const fs::path& dir) : path_((dir / ".reports.lock").string()) {
    for (int attempt = 0; attempt < 100; ++attempt) {
      const int fd = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
      if (fd < 0) throw InputError(path_ + ": cannot create the reports' lock file (" + std::strerror(errno) + ")");
      if (::flock(fd, LOCK_EX) != 0) {  // no locks on this file system: write alone, as before
        fd_ = fd;
        locked_ = false;
        return;
      }
      struct stat a {}, b {};
      if (::fstat(fd, &a) == 0 && ::stat(path_.c_str(), &b) == 0 && a.st_ino == b.st_ino && a.st_dev == b.st_dev) {
        fd_ = fd;
        return;
      }
      ::close(fd);  // removed and made anew by another writer meanwhile: again
    }
    throw InputError(path_ + ": cannot take the reports' lock");
  }
  ~ReportsLock() {
    if (locked_) ::unlink(path_.c_str());
    ::close(fd_);
  }
  ReportsLock(const ReportsLock&) = delete;
  ReportsLock& operator=(const ReportsLock&) = delete;

 private:
  std::string path_;
  int fd_ = -1;
  bool locked_ = true;
};

// A report of DIR that parses, or null (none yet, or not ours to trust).
nlohmann::json read_report_or_null(const fs::path& p) {
  std::error_code ec;
  if (!fs::is_regular_file(p, ec)) return nullptr;
  try {
    return read_json(p);
  } catch (const std::exception&) {
    return nullptr;
  }
}

// The videos this process left to another ("held") as they stand now: complete when their
// folder is whole, failed when the process that held them reported them failed before us, else
// still held (that process reports them when it finishes, after us).
BatchResult with_others_outcomes(const BatchResult& r, const fs::path& dir, const nlohmann::json& prev_failures) {
  BatchResult m = r;
  for (auto& v : m.videos) {
    if (v.status != "held") continue;
    std::string why;
    if (check_done_marker((dir / v.name).string(), v.fingerprint, &why) == DoneState::Complete) {
      v.status = "complete";
      v.held_by.clear();
      continue;
    }
    if (prev_failures.is_array())
      for (const auto& f : prev_failures)
        if (f.is_object() && f.value("name", "") == v.name && f.contains("error")) {
          v.status = "failed";
          v.error = f["error"].is_string() ? f["error"].get<std::string>() : f["error"].dump();
          v.held_by.clear();
        }
  }
  return m;
}

}  // namespace

nlohmann::json batch_summary(const BatchResult& r, const BatchContext& c) {
  nlohmann::json s = c.extra;
  s["manifest"] = c.manifest;
  s["out"] = c.out;
  s["shard"] = {{"index", c.shard.index}, {"count", c.shard.count}};
  s["device"] = r.device_name;
  s["jobs"] = c.jobs;
  s["max_clips"] = c.max_clips;
  int done = 0, complete = 0, failed = 0, held = 0;
  nlohmann::json list = nlohmann::json::array();
  for (const auto& v : r.videos) {
    done += v.status == "done";
    complete += v.status == "complete";
    failed += v.status == "failed";
    held += v.status == "held";
    nlohmann::json e = {{"name", v.name}, {"video", v.video}, {"boxes", v.boxes}, {"camera", v.camera},
                        {"status", v.status}};
    if (v.status == "done") e.update({{"frames", v.frames}, {"tracks", v.tracks}, {"seconds", v.seconds}});
    if (v.status == "failed") e["error"] = v.error;
    if (v.status == "held") e["held_by"] = v.held_by;
    list.push_back(std::move(e));
  }
  s["videos"] = {{"in_shard", r.videos.size()}, {"done", done}, {"complete", complete}, {"failed", failed}};
  // Only when some are: the reports of a folder one process ran alone keep their shape.
  if (held) s["videos"]["held"] = held;
  s["frames"] = r.frames;
  s["seconds"] = {{"wall", r.wall}, {"decode", r.decode}, {"preprocess", r.preprocess},
                  {"device", r.device}, {"write", r.write}};
  const double f = double(r.frames);
  s["frames_per_second"] = {{"batch", per_second(f, r.wall)}, {"decode", per_second(f, r.decode)},
                            {"preprocess", per_second(f, r.preprocess)},
                            {"device", per_second(f, r.device)}, {"write", per_second(f, r.write)}};
  s["device_calls"] = r.device_calls;
  s["mean_clips_per_call"] = r.device_calls ? double(r.clips) / double(r.device_calls) : 0.0;
  s["list"] = std::move(list);
  return s;
}

nlohmann::json batch_failures(const BatchResult& r) {
  nlohmann::json f = nlohmann::json::array();
  for (const auto& v : r.videos)
    if (v.status == "failed")
      f.push_back({{"name", v.name}, {"video", v.video}, {"boxes", v.boxes}, {"camera", v.camera},
                   {"where", v.where}, {"error", v.error}});
  return f;
}

std::string write_batch_reports(const BatchResult& r, const BatchContext& c) {
  const fs::path dir(c.out);
  const fs::path summary = dir / ("summary" + c.shard.tag() + ".json");
  const fs::path failures = dir / ("failures" + c.shard.tag() + ".json");
  ReportsLock lock(dir);
  const BatchResult m = with_others_outcomes(r, dir, read_report_or_null(failures));
  write_json(failures, batch_failures(m));
  write_json(summary, batch_summary(m, c));
  return summary.string();
}

MergedReport merge_batch_reports(const std::string& out, const std::vector<ManifestEntry>* manifest) {
  static const std::regex kShard(R"((summary|failures)\.shard-(\d+)-of-(\d+)\.json)");
  std::map<int, fs::path> summaries, failures;
  std::set<int> counts;
  std::error_code ec;
  if (!fs::is_directory(out, ec)) throw InputError("--out " + out + ": no such folder");
  for (const auto& e : fs::directory_iterator(out, ec)) {
    std::smatch m;
    const std::string name = e.path().filename().string();
    if (!std::regex_match(name, m, kShard)) continue;
    const int index = std::stoi(m[2].str()), count = std::stoi(m[3].str());
    counts.insert(count);
    (m[1] == "summary" ? summaries : failures)[index] = e.path();
  }
  if (summaries.empty())
    throw InputError(out + ": no shard reports (summary.shard-I-of-N.json) to merge");
  if (counts.size() > 1) {
    std::string list;
    for (int n : counts) list += (list.empty() ? "" : ", ") + std::to_string(n);
    throw InputError(out + ": shard reports of different shard counts (" + list +
                     "): remove the stale ones before merging");
  }
  const int N = *counts.begin();

  MergedReport m;
  nlohmann::json& s = m.summary;
  s["merged_from"] = nlohmann::json::array();
  s["list"] = nlohmann::json::array();
  m.failures = nlohmann::json::array();
  std::vector<int> found, missing;
  int64_t frames = 0;
  int in_shards = 0, done = 0, complete = 0, failed = 0, held = 0;
  double wall_max = 0, aggregate = 0;
  std::map<std::string, double> secs;
  for (int i = 0; i < N; ++i) {
    auto it = summaries.find(i);
    if (it == summaries.end()) {
      missing.push_back(i);
      continue;
    }
    found.push_back(i);
    const nlohmann::json j = read_json(it->second);
    s["merged_from"].push_back(it->second.filename().string());
    for (const char* k : {"device", "backend", "weights", "hand_model", "manifest"})
      if (j.contains(k) && !s.contains(k)) s[k] = j[k];
    const auto& v = j.at("videos");
    in_shards += v.value("in_shard", 0);
    done += v.value("done", 0);
    complete += v.value("complete", 0);
    failed += v.value("failed", 0);
    held += v.value("held", 0);
    frames += j.value("frames", int64_t(0));
    for (const auto& [k, val] : j.at("seconds").items()) secs[k] += val.get<double>();
    wall_max = std::max(wall_max, j.at("seconds").value("wall", 0.0));
    aggregate += j.at("frames_per_second").value("batch", 0.0);
    for (auto e : j.at("list")) {
      e["shard"] = i;
      s["list"].push_back(std::move(e));
    }
    if (auto f = failures.find(i); f != failures.end())
      for (auto e : read_json(f->second)) {
        e["shard"] = i;
        m.failures.push_back(std::move(e));
      }
    else
      m.problems.push_back("shard " + std::to_string(i) + ": no failures.shard-" + std::to_string(i) +
                           "-of-" + std::to_string(N) + ".json");
  }
  for (int i : missing)
    m.problems.push_back("shard " + std::to_string(i) + "/" + std::to_string(N) + " has not reported");
  s["shards"] = {{"count", N}, {"found", found}, {"missing", missing}};
  s["videos"] = {{"in_shards", in_shards}, {"done", done}, {"complete", complete}, {"failed", failed}};
  if (held) s["videos"]["held"] = held;
  s["frames"] = frames;
  // Shards run side by side, so their stage seconds are machine-seconds and the batch's rate is
  // the sum of the shards' rates.
  s["seconds"] = secs;
  s["seconds"]["wall_longest_shard"] = wall_max;
  s["frames_per_second"] = {{"aggregate", aggregate},
                            {"decode", per_second(double(frames), secs["decode"])},
                            {"preprocess", per_second(double(frames), secs["preprocess"])},
                            {"device", per_second(double(frames), secs["device"])},
                            {"write", per_second(double(frames), secs["write"])}};
  if (manifest) {
    nlohmann::json incomplete = nlohmann::json::array();
    for (const auto& e : *manifest) {
      std::string why;
      const fs::path dir = fs::path(out) / e.name;
      // Only presence and integrity: the options the shards ran with are theirs to know.
      const DoneState st = check_done_marker(dir.string(), nlohmann::json(), &why);
      if (st == DoneState::Missing || st == DoneState::Damaged) incomplete.push_back(e.name);
    }
    s["incomplete"] = incomplete;
    if (!incomplete.empty())
      m.problems.push_back(std::to_string(incomplete.size()) + " of " + std::to_string(manifest->size()) +
                           " manifest videos have no complete output folder");
  }
  s["problems"] = m.problems;
  write_json(fs::path(out) / "failures.json", m.failures);
  write_json(fs::path(out) / "summary.json", s);
  return m;
}

std::string describe_summary(const nlohmann::json& s) {
  const auto& v = s.at("videos");
  const auto& fps = s.at("frames_per_second");
  const auto& sec = s.at("seconds");
  const auto num = [](const nlohmann::json& j, const char* k) { return j.contains(k) ? j[k].get<double>() : 0.0; };
  char buf[512];
  const bool merged = s.contains("shards");
  std::snprintf(buf, sizeof buf,
                "%s: %d done, %d already complete, %d failed; %lld frames at %.2f frames/s%s\n"
                "  per stage (frames per thread-second): decode %.1f, preprocess %.1f, device %.1f, write %.1f\n",
                merged ? "merged shards" : "batch", v.value("done", 0), v.value("complete", 0),
                v.value("failed", 0), (long long)s.value("frames", int64_t(0)),
                num(fps, merged ? "aggregate" : "batch"), merged ? " (sum over shards)" : "",
                num(fps, "decode"), num(fps, "preprocess"), num(fps, "device"), num(fps, "write"));
  std::string out = buf;
  if (const int held = v.value("held", 0)) out += "  " + std::to_string(held) + " video(s) held by other processes (they report them)\n";
  if (!merged) {
    std::snprintf(buf, sizeof buf, "  wall %.2f s; device %.2f s in %lld calls of %.2f clips on average\n",
                  num(sec, "wall"), num(sec, "device"), (long long)s.value("device_calls", int64_t(0)),
                  num(s, "mean_clips_per_call"));
    out += buf;
  }
  return out;
}

}  // namespace haptic
