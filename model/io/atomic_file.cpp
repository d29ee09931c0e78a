#include "model/io/atomic_file.h"

#include "model/io/array.h"

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

#include <fcntl.h>
#include <unistd.h>

namespace haptic {

namespace {

// Unique per process and call, so two writers of the same output never share a temporary.
std::string temp_name(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  return path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
}

// A fixed table, because the signal handler that reads it may neither allocate nor lock.
// A slot is free (0), being filled or emptied (1) or holds a live path (2).
constexpr size_t kSlots = 64, kPathMax = 4096;
struct Slot {
  std::atomic<int> state{0};
  char path[kPathMax];
};
Slot g_slots[kSlots];

}  // namespace

void register_temporary(const std::string& path) {
  if (path.size() >= kPathMax) return;
  for (Slot& s : g_slots) {
    int expect = 0;
    if (!s.state.compare_exchange_strong(expect, 1, std::memory_order_acquire)) continue;
    std::memcpy(s.path, path.c_str(), path.size() + 1);
    s.state.store(2, std::memory_order_release);
    return;
  }
}

void unregister_temporary(const std::string& path) {
  for (Slot& s : g_slots) {
    if (s.state.load(std::memory_order_acquire) != 2 || path != s.path) continue;
    int expect = 2;
    if (!s.state.compare_exchange_strong(expect, 1, std::memory_order_acquire)) continue;
    s.path[0] = '\0';
    s.state.store(0, std::memory_order_release);
    return;
  }
}

void remove_live_temporaries() noexcept {
  for (Slot& s : g_slots)
    if (s.state.load(std::memory_order_acquire) == 2) ::unlink(s.path);
}

void write_file_atomic(const std::string& path,
                       const std::function<void(const std::string&)>& write) {
  const std::string tmp = temp_name(path);
  register_temporary(tmp);
  try {
    write(tmp);
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec) throw InputError(path + ": cannot rename the finished temporary file into place (" +
                             ec.message() + ")");
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    unregister_temporary(tmp);
    throw;
  }
  unregister_temporary(tmp);
}

void write_bytes_atomic(const std::string& path, const void* data, size_t size) {
  write_file_atomic(path, [&](const std::string& tmp) {
    int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) throw InputError(path + ": cannot create file (" + std::strerror(errno) + ")");
    const auto* p = static_cast<const uint8_t*>(data);
    size_t left = size;
    while (left > 0) {
      ssize_t n = ::write(fd, p, left);
      if (n < 0) {
        if (errno == EINTR) continue;
        int e = errno;
        ::close(fd);
        throw InputError(path + ": write failed (" + std::strerror(e) + ")");
      }
      p += n;
      left -= static_cast<size_t>(n);
    }
    // The rename must not become visible before the data is on disk.
    int synced = ::fsync(fd), sync_errno = errno;
    if (::close(fd) != 0 || synced != 0)
      throw InputError(path + ": cannot flush file (" +
                       std::strerror(synced != 0 ? sync_errno : errno) + ")");
  });
}

}  // namespace haptic
