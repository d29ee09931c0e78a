#include "model/ref/gemm_table.h"

#include "model/io/random_weights.h"
#include "model/io/user_cache.h"
#include "model/ref/cpu_isa.h"

#include <nlohmann/json.hpp>
#include <omp.h>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace haptic::ref {

namespace {

// Products are measured with at most this many rows: the libraries' rates have settled by then
// (their row blocks are 100-300 rows) and the ViT-H window's shapes cost ~2 s once per machine
// (2 cores, AVX2) instead of ~10 s at their full 3072 rows.
constexpr int kMaxMeasuredRows = 512;
// Each trial runs the product often enough to last this long, so that the clock's resolution and
// the cost of waking the threads do not decide between two libraries.
constexpr double kTrialSeconds = 2e-3;
constexpr int kRounds = 2;
constexpr double kClearlyFaster = 1.05;
// Part of the machine key: a table measured under other rules is measured again.
constexpr const char* kTableRules = "rules 2 (serial below 2^24 MACs)";

// FNV-1a: a file name that is the same for every build on one machine.
std::string hex_hash(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
  return b;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// An exclusive lock on <path>.lock for as long as it lives (none where the file cannot open).
struct FileLock {
  int fd = -1;
  explicit FileLock(const std::string& path) {
    fd = ::open((path + ".lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd >= 0) ::flock(fd, LOCK_EX);
  }
  ~FileLock() {
    if (fd >= 0) ::close(fd);  // releases the lock
  }
};

}  // namespace

GemmTable& GemmTable::instance() {
  static GemmTable t = [] {
    const std::string machine = machine_key();
    const char* env = std::getenv("HAPTIC_GEMM_TABLE");
    std::string path = env ? std::string(env) : default_path(machine);
    if (path == "off") path.clear();
    return GemmTable(path, machine);
  }();
  return t;
}

GemmTable::GemmTable(std::string path, std::string machine)
    : path_(std::move(path)), machine_(std::move(machine)) {}

std::string GemmTable::machine_key() {
  std::ostringstream k;
  k << cpu_model_name() << "; " << isa_name(cpu_isa()) << "; " << omp_get_max_threads() << " threads";
  for (GemmBackend b : kAllGemmBackends) k << "; " << gemm_backend_version(b);
  k << "; " << kTableRules;
  return k.str();
}

std::string GemmTable::default_path(const std::string& machine) {
  const std::string dir = user_cache_dir();
  if (dir.empty()) return "";
  return (std::filesystem::path(dir) / ("gemm-" + hex_hash(machine) + ".json")).string();
}

std::string GemmTable::shape_key(int M, int N, int K) {
  char b[48];
  std::snprintf(b, sizeof b, "m%d_n%d_k%d", gemm_row_class(M), N, K);
  return b;
}

GemmBackend GemmTable::pick(int M, int N, int K) {
  const std::string key = shape_key(M, N, K);
  std::lock_guard<std::mutex> lock(mu_);
  if (auto it = entries_.find(key); it != entries_.end()) return it->second.best;
  if (path_.empty()) {
    entries_[key] = measure(M, N, K);
    ++measured_here_;
    return entries_[key].best;
  }
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(path_).parent_path(), ec);
  const FileLock file_lock(path_);
  // Another process may have measured it meanwhile: its choice is the one to share.
  if (load_locked())
    if (auto it = entries_.find(key); it != entries_.end()) return it->second.best;
  entries_[key] = measure(M, N, K);
  ++measured_here_;
  save_locked();
  return entries_[key].best;
}

void GemmTable::refresh() {
  std::lock_guard<std::mutex> lock(mu_);
  if (path_.empty()) return;
  const FileLock file_lock(path_);
  load_locked();
}

bool GemmTable::load_locked() {
  std::ifstream f(path_);
  if (!f) return false;
  nlohmann::json j;
  try {
    f >> j;
    if (j.at("machine").get<std::string>() != machine_) return false;
    for (const auto& [key, e] : j.at("shapes").items()) {
      GemmMeasure m;
      int M = 0, N = 0, K = 0;
      if (std::sscanf(key.c_str(), "m%d_n%d_k%d", &M, &N, &K) != 3 ||
          !gemm_backend_from_name(e.at("backend").get<std::string>(), m.best) ||
          !gemm_backend_runs(m.best, gemm_runs_serial(M, N, K)))
        continue;  // measured again
      m.gflops = e.at("gflops").get<std::map<std::string, double>>();
      m.measured_m = e.at("measured_m").get<int>();
      entries_.emplace(key, m);  // entries already chosen in this process stay
    }
  } catch (const std::exception& e) {
    if (!loaded_)
      std::fprintf(stderr, "haptic: GEMM table %s is unreadable (%s); measuring again\n",
                   path_.c_str(), e.what());
    loaded_ = true;
    return false;
  }
  loaded_ = true;
  return true;
}

void GemmTable::save_locked() const {
  nlohmann::json shapes = nlohmann::json::object();
  for (const auto& [key, m] : entries_)
    shapes[key] = {{"backend", gemm_backend_name(m.best)}, {"gflops", m.gflops},
                   {"measured_m", m.measured_m}};
  const nlohmann::json j = {{"machine", machine_}, {"shapes", shapes}};
  // Written aside and renamed: a reader never sees half a file.
  const std::string tmp = path_ + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream f(tmp);
    f << j.dump(1) << "\n";
    if (!f) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      return;  // a read-only cache: the table stays in memory
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path_, ec);
  if (ec) std::filesystem::remove(tmp, ec);
}

GemmMeasure GemmTable::measure(int M, int N, int K) const {
  GemmMeasure r;
  const int m = std::min(gemm_row_class(M), kMaxMeasuredRows);
  r.measured_m = m;
  const std::vector<float> X = uniform_floats(size_t(m) * K, 1), W = uniform_floats(size_t(N) * K, 2);
  std::vector<float> Y(size_t(m) * N);
  std::vector<GemmBackend> cands;
  // The mode of the real shape, whatever the rows measured.
  const bool serial = gemm_runs_serial(M, N, K);
  for (GemmBackend b : kAllGemmBackends)
    if (gemm_backend_runs(b, serial)) cands.push_back(b);
  std::vector<int> reps(cands.size(), 1);
  std::vector<double> best(cands.size(), 1e300);
  // A first call each (libraries open, kernels compile), which also sizes the trials.
  for (size_t i = 0; i < cands.size(); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    gemm_nt_on(cands[i], serial, X.data(), K, W.data(), K, Y.data(), N, m, N, K, 0.f);
    reps[i] = std::clamp(int(kTrialSeconds / std::max(seconds_since(t0), 1e-7)), 1, 1000);
  }
  // Rounds in turn, so a change of load on the machine meets every library alike; the best
  // trial of each counts.
  for (int round = 0; round < kRounds; ++round)
    for (size_t i = 0; i < cands.size(); ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      for (int k = 0; k < reps[i]; ++k)
        gemm_nt_on(cands[i], serial, X.data(), K, W.data(), K, Y.data(), N, m, N, K, 0.f);
      best[i] = std::min(best[i], seconds_since(t0) / reps[i]);
    }
  // OpenBLAS (first) stays unless another is clearly faster: two libraries within the noise of
  // a shared machine would otherwise trade places from one machine's table to the next.
  size_t win = 0;
  for (size_t i = 0; i < cands.size(); ++i) {
    r.gflops[gemm_backend_name(cands[i])] = 2.0 * m * N * K / best[i] * 1e-9;
    if (best[i] * kClearlyFaster < best[win]) win = i;
  }
  r.best = cands[win];
  return r;
}

std::map<std::string, GemmMeasure> GemmTable::entries() const {
  std::lock_guard<std::mutex> lock(mu_);
  return entries_;
}

int GemmTable::measured_here() const {
  std::lock_guard<std::mutex> lock(mu_);
  return measured_here_;
}

}  // namespace haptic::ref
