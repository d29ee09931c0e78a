#pragma once
// The output folder of `haptic run` (and `haptic demo`) as one unit, the way `haptic batch`
// commits each video's folder (host/batch/video_dir.h): the outputs are written into a hidden
// sibling DIR/../.<name>.partial.<pid> and swapped in for DIR in one step at the end, so DIR is
// never a mix of two runs (an older left.* beside a newer right.*) and never half written.
//
// Before anything is decoded the constructor checks that DIR can be made: `--out` is not empty,
// not an existing file, its parent can be created, and a probe file can be created, written and
// renamed there (the error says why, with the system's reason). A non-empty DIR that does not
// hold an earlier run's outputs (no summary.json of ours) is refused unless `force`. Staging
// folders left by a killed run (their process is gone) are removed.
#include <string>

namespace haptic {

// Creates `dir`'s parents as needed and checks that files can be created, written and renamed
// in `dir` (which must exist), with a probe file that is removed again. InputError naming
// `what` (e.g. "--out DIR") and the system's reason otherwise.
void probe_writable_folder(const std::string& dir, const std::string& what);

// True when `dir` holds the outputs of an earlier `haptic run` (its summary.json parses and
// names frames and tracks).
bool holds_earlier_run(const std::string& dir);

class RunOutputFolder {
 public:
  RunOutputFolder(const std::string& out, bool force);
  // Without commit(): the staging folder and everything in it are removed.
  ~RunOutputFolder();
  RunOutputFolder(const RunOutputFolder&) = delete;
  RunOutputFolder& operator=(const RunOutputFolder&) = delete;

  // Where the outputs are written until commit().
  const std::string& staging() const { return staging_; }
  // The final folder, absolute.
  const std::string& final_dir() const { return final_; }
  // Puts the staging folder in place of the final one (an atomic exchange where the file
  // system has one), removing the earlier contents.
  void commit();

 private:
  std::string final_, staging_;
  bool committed_ = false;
};

}  // namespace haptic
