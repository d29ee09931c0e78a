#pragma once
// Ctrl-C (SIGINT), SIGTERM and SIGHUP end the program without half-written outputs: every
// output appears under its final name only when complete (model/io/atomic_file.h), and the
// handler unlinks the temporaries still being written, then exits with 128 + the signal.
namespace haptic {

void install_signal_cleanup();

}  // namespace haptic
