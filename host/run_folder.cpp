#include "host/run_folder.h"

#include "host/batch/instance_id.h"
#include "host/batch/video_dir.h"
#include "model/io/array.h"

#include <nlohmann/json.hpp>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace haptic {

namespace fs = std::filesystem;

namespace {

constexpr const char* kPartial = ".partial.";

std::string reason(int e) { return std::strerror(e); }

// Removes .<name>.partial.<host>.<pid>.<random> siblings of this host whose process no longer
// runs (and .<name>.partial.<pid> ones, the naming before host names). Another host's are left
// alone: whether its process runs cannot be seen from here.
void remove_stale_staging(const fs::path& parent, const std::string& name) {
  const std::string prefix = "." + name + kPartial;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(parent, ec)) {
    const std::string n = e.path().filename().string();
    if (n.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string id = n.substr(prefix.size());
    std::string host = host_name_for_files();
    long pid = 0;
    if (!parse_instance_id(id, &host, &pid)) {
      char* end = nullptr;
      pid = std::strtol(id.c_str(), &end, 10);
      if (id.empty() || *end != '\0') continue;
    }
    if (pid <= 0 || host != host_name_for_files()) continue;
    if (::kill(pid_t(pid), 0) == 0 || errno == EPERM) continue;  // still running
    std::error_code ignored;
    fs::remove_all(e.path(), ignored);
  }
}

}  // namespace

void probe_writable_folder(const std::string& dir, const std::string& what) {
  // Many processes may probe one shared folder at once (shards starting together): the name is
  // theirs alone by host, PID and a random part.
  const std::string probe = (fs::path(dir) / (".haptic_probe." + unique_name_part())).string();
  const std::string moved = probe + ".renamed";
  int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError(what + ": cannot create files there (" + reason(errno) + ")");
  const char byte = 'h';
  const bool wrote = ::write(fd, &byte, 1) == 1;
  const int e = errno;
  ::close(fd);
  if (!wrote) {
    ::unlink(probe.c_str());
    throw InputError(what + ": cannot write files there (" + reason(e) + ")");
  }
  if (::rename(probe.c_str(), moved.c_str()) != 0) {
    const int re = errno;
    ::unlink(probe.c_str());
    throw InputError(what + ": cannot rename files there (" + reason(re) + ")");
  }
  ::unlink(moved.c_str());
}

bool holds_earlier_run(const std::string& dir) {
  std::ifstream f(fs::path(dir) / "summary.json", std::ios::binary);
  if (!f) return false;
  std::stringstream ss;
  ss << f.rdbuf();
  try {
    const nlohmann::json j = nlohmann::json::parse(ss.str());
    return j.is_object() && j.contains("frames") && j.contains("tracks");
  } catch (const std::exception&) {
    return false;
  }
}

bool holds_detection(const std::string& dir, bool under_inputs) {
  static const std::set<std::string> detect_files = {"boxes.json", "keypoints.json", "detect.mp4"};
  static const std::set<std::string> kept_files = {"boxes.json", "keypoints.json"};
  const auto only = [](const fs::path& d, const std::set<std::string>& names) {
    std::error_code ec;
    bool any = false;
    for (const auto& e : fs::directory_iterator(d, ec)) {
      if (!e.is_regular_file(ec) || !names.count(e.path().filename().string())) return false;
      any = true;
    }
    return any && !ec;
  };
  if (!under_inputs) return only(dir, detect_files);
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().filename() != "inputs") return false;
  return !ec && only(fs::path(dir) / "inputs", kept_files);
}

RunOutputFolder::RunOutputFolder(const std::string& out, bool force, FolderFor for_) {
  if (out.empty()) throw InputError("--out: empty path (expected an output folder)");
  std::error_code ec;
  fs::path p = fs::absolute(fs::path(out), ec);
  if (ec) throw InputError("--out " + out + ": " + ec.message());
  p = p.lexically_normal();
  if (p.filename().empty()) p = p.parent_path();  // "out/" names "out"
  final_ = p.string();
  const std::string what = "--out " + out;
  const fs::file_status st = fs::status(p, ec);
  if (fs::exists(st) && !fs::is_directory(st))
    throw InputError(what + ": exists and is not a folder");
  const bool ours = for_ == FolderFor::Run ? holds_earlier_run(final_) || holds_detection(final_, true)
                                            : holds_detection(final_, false);
  if (fs::is_directory(st) && !fs::is_empty(p, ec) && !ours && !force)
    throw InputError(what + (for_ == FolderFor::Run
                                 ? ": the folder is not empty and holds no earlier run's outputs (no summary.json); "
                                 : ": the folder is not empty and holds other files than an earlier `haptic detect`'s "
                                   "(boxes.json, keypoints.json, detect.mp4); ") +
                     "choose another folder or pass --force to replace its contents");
  const fs::path parent = p.parent_path();
  fs::create_directories(parent, ec);
  if (!fs::is_directory(parent, ec))
    throw InputError(what + ": cannot create the folder " + parent.string() + " (" +
                     (ec ? ec.message() : std::string("not a folder")) + ")");
  remove_stale_staging(parent, p.filename().string());
  staging_ = (parent / ("." + p.filename().string() + kPartial + unique_name_part())).string();
  fs::remove_all(staging_, ec);
  if (::mkdir(staging_.c_str(), 0755) != 0)
    throw InputError(what + ": cannot create folders in " + parent.string() + " (" + reason(errno) + ")");
  try {
    probe_writable_folder(staging_, what);
  } catch (...) {
    fs::remove_all(staging_, ec);
    throw;
  }
}

RunOutputFolder::~RunOutputFolder() {
  if (committed_) return;
  std::error_code ignored;
  fs::remove_all(staging_, ignored);
}

void RunOutputFolder::commit() {
  commit_video_dir(staging_, final_);
  committed_ = true;
}

std::string RunOutputFolder::carry_inputs(const std::string& boxes) {
  std::error_code ec;
  const fs::path inputs = fs::path(final_) / "inputs";
  const fs::path b = fs::absolute(boxes, ec).lexically_normal();
  const fs::path rel = b.lexically_relative(inputs);
  if (ec || rel.empty() || *rel.begin() == ".." || !fs::is_directory(inputs, ec)) return boxes;
  const fs::path copy = fs::path(staging_) / "inputs";
  fs::copy(inputs, copy, fs::copy_options::recursive | fs::copy_options::overwrite_existing, ec);
  if (ec) throw InputError("--out " + final_ + ": cannot copy " + inputs.string() + " into the new run (" + ec.message() + ")");
  return (copy / rel).string();
}

std::string RunOutputFolder::keep_inputs() {
  std::error_code ec;
  const fs::path inputs = fs::path(staging_) / "inputs";
  if (committed_ || !fs::is_directory(inputs, ec)) return "";
  if (!fs::exists(final_, ec) || fs::is_empty(final_, ec) || holds_detection(final_, true)) {
    // The staging folder holds only what the run had written before it failed: keep inputs/ alone.
    for (const auto& e : fs::directory_iterator(staging_, ec))
      if (e.path().filename() != "inputs") fs::remove_all(e.path(), ec);
    commit();
    return (fs::path(final_) / "inputs").string();
  }
  // DIR holds an earlier run: it stays, and the detection goes beside it in a folder of its own.
  const std::string beside = final_ + ".detection";
  if (fs::exists(beside, ec) && !holds_detection(beside, true)) return "";
  const std::string moved = staging_ + ".detection";
  fs::remove_all(moved, ec);
  fs::create_directories(moved, ec);
  fs::rename(inputs, fs::path(moved) / "inputs", ec);
  if (ec) return "";
  commit_video_dir(moved, beside);
  return (fs::path(beside) / "inputs").string();
}

}  // namespace haptic
