#pragma once
// How one video's output folder DIR/<name>/ becomes complete, and how a later run knows it is.
// Outputs are written into a staging folder DIR/.partial/<name>/<host>.<pid>.<random>/ first
// (by the process holding the video's lock, host/batch/video_lock.h); then `.done` is written there (the list
// of the folder's files with their sizes and FNV-1a hashes, and the fingerprint of the inputs
// and options that made them); then the folder is renamed to DIR/<name> in one step (an
// atomic exchange with any earlier folder of that name). So DIR/<name>/ is always absent or
// whole, a run killed at any moment leaves at most a DIR/.partial/<name>/ that the next run
// throws away, and a finished video is never lost.
#include <nlohmann/json.hpp>

#include <string>

namespace haptic {

// DIR/.partial/<name>/<instance_id()>: where this process writes a video's outputs before they
// are committed. Named by host, PID and a random part, so no two processes share one even when
// the lock cannot be had (docs/batch.md, shared file systems).
std::string staging_dir(const std::string& out, const std::string& name);

// Removes everything left in DIR/.partial/<name>/ but its lock file: the staging folders of
// processes that died on this video (and the single folder of the layout before locks). Only
// for the holder of the video's lock; only this name's, so shards sharing DIR never touch each
// other's work.
void discard_staging(const std::string& out, const std::string& name);

// Writes `.done` into `dir` (written under a temporary name, then renamed): every regular file
// of the folder, sorted by name, with its size and hash, and `fingerprint`.
void write_done_marker(const std::string& dir, const nlohmann::json& fingerprint);

enum class DoneState {
  Missing,   // no folder or no .done
  Complete,  // .done matches the folder and the fingerprint
  Changed,   // complete, but made from other inputs or options
  Damaged,   // a listed file is missing or differs
};

// `why` says what differs for Changed and Damaged.
DoneState check_done_marker(const std::string& dir, const nlohmann::json& fingerprint, std::string* why);

// Renames the staging folder to DIR/<name>, replacing (atomically, where the file system can
// exchange two names) an earlier folder of that name, which is then removed.
void commit_video_dir(const std::string& staging, const std::string& final_dir);

}  // namespace haptic
