#include "host/batch/video_lock.h"

#include "host/batch/instance_id.h"
#include "model/io/array.h"

#include <cerrno>
#include <cstring>
#include <filesystem>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

namespace haptic {

namespace fs = std::filesystem;

namespace {

std::string read_holder(int fd) {
  char buf[256] = {};
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  std::string s = n > 0 ? std::string(buf, size_t(n)) : std::string();
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s.empty() ? "another process" : s;
}

// The file at `path` is still the one `fd` has open (it was not removed and made anew while we
// waited for its lock).
bool still_at_path(int fd, const std::string& path) {
  struct stat a {}, b {};
  return ::fstat(fd, &a) == 0 && ::stat(path.c_str(), &b) == 0 && a.st_dev == b.st_dev && a.st_ino == b.st_ino;
}

}  // namespace

std::string video_work_dir(const std::string& out, const std::string& name) {
  return (fs::path(out) / ".partial" / name).string();
}

std::unique_ptr<VideoLock> VideoLock::try_take(const std::string& out, const std::string& name, std::string* holder) {
  const std::string work = video_work_dir(out, name);
  const std::string path = (fs::path(work) / ".lock").string();
  // A few rounds: each lost one means another process removed the folder or the lock file
  // between two of our steps (it finished the video, or it gave up an empty folder).
  for (int attempt = 0; attempt < 100; ++attempt) {
    std::error_code ec;
    fs::create_directories(work, ec);
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      if (errno == ENOENT) continue;  // the folder went away under us
      throw InputError(path + ": cannot create the video's lock file (" + std::strerror(errno) + ")");
    }
    std::unique_ptr<VideoLock> l(new VideoLock);
    l->path_ = path;
    l->work_ = work;
    l->partial_ = (fs::path(out) / ".partial").string();
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int e = errno;
      if (e == EWOULDBLOCK) {
        if (holder) *holder = read_holder(fd);
        ::close(fd);
        return nullptr;
      }
      if (e == ENOLCK || e == EOPNOTSUPP || e == ENOSYS || e == EINVAL) {
        l->fd_ = fd;
        l->warning_ = path + ": the file system gives no locks (" + std::string(std::strerror(e)) +
                      "): another process may compute this video too (docs/batch.md, shared file systems)";
        return l;
      }
      ::close(fd);
      throw InputError(path + ": cannot lock (" + std::strerror(e) + ")");
    }
    if (!still_at_path(fd, path)) {
      ::close(fd);
      continue;
    }
    l->fd_ = fd;
    const std::string me = "host " + host_name_for_files() + " pid " + std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd, 0) == 0 && ::pwrite(fd, me.data(), me.size(), 0) < 0) {
      // Only the name shown to a process that finds the lock held: the lock itself is taken.
    }
    return l;
  }
  throw InputError(path + ": the lock file keeps being removed and made anew; is another process looping on it?");
}

VideoLock::~VideoLock() { release(); }

void VideoLock::release() {
  if (released_) return;
  released_ = true;
  if (fd_ < 0) return;
  // Removed while still locked: a process that opened it meanwhile finds, once it has the lock,
  // that the file is no longer at the path and starts over (still_at_path).
  ::unlink(path_.c_str());
  ::close(fd_);
  fd_ = -1;
  ::rmdir(work_.c_str());     // only when empty: another process may have begun anew
  ::rmdir(partial_.c_str());  // likewise
}

}  // namespace haptic
