#include "host/signals.h"

#include "model/io/atomic_file.h"

#include <csignal>
#include <cstring>

#include <unistd.h>

namespace haptic {

namespace {

// Only async-signal-safe calls: the signal may land inside malloc, a lock or a Vulkan call,
// so no destructors or stdio run; the temporaries are unlinked and the process ends at once.
extern "C" void on_signal(int sig) {
  remove_live_temporaries();
  const char* what = sig == SIGINT ? "interrupted" : sig == SIGTERM ? "terminated" : "hung up";
  const char* a = "\nhaptic: ";
  const char* b = "; incomplete outputs removed\n";
  ssize_t ignored = ::write(STDERR_FILENO, a, std::strlen(a));
  ignored = ::write(STDERR_FILENO, what, std::strlen(what));
  ignored = ::write(STDERR_FILENO, b, std::strlen(b));
  (void)ignored;
  ::_exit(128 + sig);
}

}  // namespace

void install_signal_cleanup() {
  struct sigaction sa;
  std::memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  // A second signal while the first is handled would cut the cleanup short.
  sigaddset(&sa.sa_mask, SIGINT);
  sigaddset(&sa.sa_mask, SIGTERM);
  sigaddset(&sa.sa_mask, SIGHUP);
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaction(sig, &sa, nullptr);
}

}  // namespace haptic
