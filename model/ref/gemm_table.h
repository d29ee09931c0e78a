#pragma once
// Which GEMM library runs each product shape on this machine: measured the first time the shape
// is seen, then kept in a file per machine, as the Vulkan pipeline cache is, so every later
// process (and every process racing it: the file is locked while measuring) makes the same
// choice and so computes the same numbers.
//
// File: $HAPTIC_GEMM_TABLE, else $XDG_CACHE_HOME/haptic-vk/gemm-<machine>.json, else under
// $HOME/.cache; HAPTIC_GEMM_TABLE=off keeps the table in memory only. The machine key (CPU model,
// instruction-set level, threads, each library's version) is stored in the file: a file written
// under another key is measured again.
#include "model/ref/gemm_backends.h"

#include <map>
#include <mutex>
#include <string>

namespace haptic::ref {

struct GemmMeasure {
  GemmBackend best = GemmBackend::OpenBlas;
  std::map<std::string, double> gflops;  // per backend name, at the measured shape
  int measured_m = 0;                    // the row count it was measured at
};

class GemmTable {
 public:
  // The process's table (file and key from the environment on first use).
  static GemmTable& instance();
  // A table on its own file ("" for none), for tests.
  GemmTable(std::string path, std::string machine);

  GemmBackend pick(int M, int N, int K);
  // Reads the file's shapes (those another process measured) into the table.
  void refresh();
  const std::string& path() const { return path_; }
  const std::string& machine() const { return machine_; }
  // Shapes measured so far in this process (from the file or by measuring).
  std::map<std::string, GemmMeasure> entries() const;
  // How many shapes this process measured itself (not found in the file).
  int measured_here() const;

  // The key of a shape: rows rounded up to a power of two (the window size changes M only).
  static std::string shape_key(int M, int N, int K);
  // The machine key of this process.
  static std::string machine_key();
  static std::string default_path(const std::string& machine);

 private:
  bool load_locked();  // reads the file into entries_ (false if absent, unreadable or foreign)
  void save_locked() const;
  GemmMeasure measure(int M, int N, int K) const;

  std::string path_, machine_;
  mutable std::mutex mu_;
  std::map<std::string, GemmMeasure> entries_;
  int measured_here_ = 0;
  bool loaded_ = false;
};

}  // namespace haptic::ref
