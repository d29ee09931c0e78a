#include "host/batch/video_dir.h"

#include "host/batch/instance_id.h"
#include "host/batch/video_lock.h"
#include "host/file_hash.h"
#include "model/io/array.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include <fcntl.h>
#include <unistd.h>

namespace haptic {

namespace fs = std::filesystem;

namespace {

constexpr const char* kDone = ".done";

nlohmann::json list_files(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().filename() != kDone) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  nlohmann::json files = nlohmann::json::array();
  for (const auto& n : names) {
    const std::string p = (fs::path(dir) / n).string();
    files.push_back({{"name", n}, {"bytes", fs::file_size(p)}, {"fnv1a64", file_hash_fnv1a64(p)}});
  }
  return files;
}

}  // namespace

std::string staging_dir(const std::string& out, const std::string& name) {
  return (fs::path(video_work_dir(out, name)) / instance_id()).string();
}

void discard_staging(const std::string& out, const std::string& name) {
  const fs::path work = video_work_dir(out, name);
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(work, ec))
    if (e.path().filename() != ".lock") fs::remove_all(e.path(), ec);
  fs::remove_all(work.string() + ".old", ec);  // the layout before locks kept one beside it
}

void write_done_marker(const std::string& dir, const nlohmann::json& fingerprint) {
  nlohmann::json j;
  j["files"] = list_files(dir);
  j["inputs"] = fingerprint;
  const fs::path final_path = fs::path(dir) / kDone;
  const std::string tmp = final_path.string() + ".tmp." + unique_name_part();
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f << j.dump(2) << "\n";
    f.close();
    if (!f) throw InputError(tmp + ": cannot write the completion marker");
  }
  std::error_code ec;
  fs::rename(tmp, final_path, ec);
  if (ec) throw InputError(final_path.string() + ": cannot write the completion marker: " + ec.message());
}

DoneState check_done_marker(const std::string& dir, const nlohmann::json& fingerprint, std::string* why) {
  const fs::path marker = fs::path(dir) / kDone;
  std::error_code ec;
  if (!fs::is_regular_file(marker, ec)) return DoneState::Missing;
  nlohmann::json j;
  try {
    std::ifstream f(marker, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    j = nlohmann::json::parse(ss.str());
    const auto& files = j.at("files");
    for (const auto& e : files) {
      const fs::path p = fs::path(dir) / e.at("name").get<std::string>();
      if (!fs::is_regular_file(p, ec)) {
        if (why) *why = p.string() + " is missing";
        return DoneState::Damaged;
      }
      if (fs::file_size(p) != e.at("bytes").get<uint64_t>() ||
          file_hash_fnv1a64(p.string()) != e.at("fnv1a64").get<std::string>()) {
        if (why) *why = p.string() + " differs from the file recorded in " + marker.string();
        return DoneState::Damaged;
      }
    }
  } catch (const std::exception& e) {
    if (why) *why = marker.string() + " cannot be read (" + e.what() + ")";
    return DoneState::Damaged;
  }
  if (j.value("inputs", nlohmann::json()) != fingerprint) {
    if (why) {
      std::string keys;
      const auto old = j.value("inputs", nlohmann::json::object());
      for (const auto& [k, v] : fingerprint.items())
        if (!old.contains(k) || old[k] != v) keys += (keys.empty() ? "" : ", ") + k;
      for (const auto& [k, v] : old.items())
        if (!fingerprint.contains(k)) keys += (keys.empty() ? "" : ", ") + k;
      *why = "made with other inputs or options (" + keys + ")";
    }
    return DoneState::Changed;
  }
  return DoneState::Complete;
}

void commit_video_dir(const std::string& staging, const std::string& final_dir) {
  std::error_code ec;
  if (!fs::exists(final_dir, ec)) {
    fs::rename(staging, final_dir, ec);
    if (ec) throw InputError(final_dir + ": cannot move the finished outputs in place: " + ec.message());
    return;
  }
  // Exchanging the two names keeps DIR/<name> whole at every instant; the earlier folder then
  // sits at the staging name and is removed.
  if (renameat2(AT_FDCWD, staging.c_str(), AT_FDCWD, final_dir.c_str(), RENAME_EXCHANGE) == 0) {
    fs::remove_all(staging, ec);
    return;
  }
  // A file system without exchange: move the earlier folder aside first. A kill between the two
  // renames leaves no DIR/<name>, so the video is recomputed, never half-read.
  const std::string old = staging + ".old";
  fs::remove_all(old, ec);
  fs::rename(final_dir, old, ec);
  if (ec) throw InputError(final_dir + ": cannot replace the earlier outputs: " + ec.message());
  fs::rename(staging, final_dir, ec);
  if (ec) throw InputError(final_dir + ": cannot move the finished outputs in place: " + ec.message());
  fs::remove_all(old, ec);
}

}  // namespace haptic
