#include "host/run_folder.h"

#include "host/batch/video_dir.h"
#include "model/io/array.h"

#include <nlohmann/json.hpp>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace haptic {

namespace fs = std::filesystem;

namespace {

constexpr const char* kPartial = ".partial.";

std::string reason(int e) { return std::strerror(e); }

// Removes .<name>.partial.<pid> siblings whose process no longer runs.
void remove_stale_staging(const fs::path& parent, const std::string& name) {
  const std::string prefix = "." + name + kPartial;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(parent, ec)) {
    const std::string n = e.path().filename().string();
    if (n.compare(0, prefix.size(), prefix) != 0) continue;
    char* end = nullptr;
    const long pid = std::strtol(n.c_str() + prefix.size(), &end, 10);
    if (pid <= 0 || *end != '\0') continue;
    if (::kill(pid_t(pid), 0) == 0 || errno == EPERM) continue;  // still running
    std::error_code ignored;
    fs::remove_all(e.path(), ignored);
  }
}

}  // namespace

void probe_writable_folder(const std::string& dir, const std::string& what) {
  const std::string probe = (fs::path(dir) / (".haptic_probe." + std::to_string(::getpid()))).string();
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

RunOutputFolder::RunOutputFolder(const std::string& out, bool force) {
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
  if (fs::is_directory(st) && !fs::is_empty(p, ec) && !holds_earlier_run(final_) && !force)
    throw InputError(what + ": the folder is not empty and holds no earlier run's outputs (no summary.json); "
                     "choose another folder or pass --force to replace its contents");
  const fs::path parent = p.parent_path();
  fs::create_directories(parent, ec);
  if (!fs::is_directory(parent, ec))
    throw InputError(what + ": cannot create the folder " + parent.string() + " (" +
                     (ec ? ec.message() : std::string("not a folder")) + ")");
  remove_stale_staging(parent, p.filename().string());
  staging_ = (parent / ("." + p.filename().string() + kPartial + std::to_string(::getpid()))).string();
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

}  // namespace haptic
