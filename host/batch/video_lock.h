#pragma once
// One video of a batch is computed by one live process at a time, whatever the number of
// processes on the output folder (two instances of one shard, a requeued task whose first
// instance still runs, a user who starts a shard twice): the process that computes DIR/<name>/
// holds an flock(2) on DIR/.partial/<name>/.lock for the video's whole life, from before its
// staging folder is made until after the folder is committed. Another process that finds the
// lock held skips the video; the kernel drops the lock of a process that dies (SIGKILL, node
// lost), so the next process to try takes the video over and throws the dead one's staging away.
//
// The lock file is removed by its holder while it still holds it; a process that locked a file
// which is no longer the one at the path (removed, then made anew by a third process) lets it go
// and tries again, so two processes never both believe they hold one video.
#include <memory>
#include <string>

namespace haptic {

// DIR/.partial/<name>/: the video's lock file and the staging folders of its computations.
std::string video_work_dir(const std::string& out, const std::string& name);

class VideoLock {
 public:
  // Takes the lock of video `name` in `out`, or returns null when a live process holds it
  // (`holder`: who, as the holder wrote it: "host <h> pid <p>"). A file system that refuses
  // locks (ENOLCK, EOPNOTSUPP: NFS without a lock manager, say) gives an unlocked VideoLock whose
  // warning() says so: the video is computed, but two processes may then compute it both (the
  // outputs stay whole: each commit is one rename). InputError when the lock file cannot be made.
  static std::unique_ptr<VideoLock> try_take(const std::string& out, const std::string& name, std::string* holder);

  ~VideoLock();
  VideoLock(const VideoLock&) = delete;
  VideoLock& operator=(const VideoLock&) = delete;

  // Removes the lock file and lets the lock go (idempotent); the video's work folder and
  // DIR/.partial are removed too when nothing else is left in them.
  void release();
  const std::string& warning() const { return warning_; }

 private:
  VideoLock() = default;
  int fd_ = -1;
  bool released_ = false;
  std::string path_, work_, partial_, warning_;
};

}  // namespace haptic
