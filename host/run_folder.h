#pragma once
// The output folder of `haptic run` (and `haptic demo`) as one unit, the way `haptic batch`
// commits each video's folder (host/batch/video_dir.h): the outputs are written into a hidden
// sibling DIR/../.<name>.partial.<host>.<pid>.<random> and swapped in for DIR in one step at the end, so DIR is
// never a mix of two runs (an older left.* beside a newer right.*) and never half written.
//
// Before anything is decoded the constructor checks that DIR can be made: `--out` is not empty,
// not an existing file, its parent can be created, and a probe file can be created, written and
// renamed there (the error says why, with the system's reason). A non-empty DIR that does not
// hold the command's earlier outputs (FolderFor) is refused unless `force`. Staging
// folders left by a killed run on this host (their process is gone) are removed.
#include <string>

namespace haptic {

// Creates `dir`'s parents as needed and checks that files can be created, written and renamed
// in `dir` (which must exist), with a probe file that is removed again. InputError naming
// `what` (e.g. "--out DIR") and the system's reason otherwise.
void probe_writable_folder(const std::string& dir, const std::string& what);

// True when `dir` holds the outputs of an earlier `haptic run` (its summary.json parses and
// names frames and tracks).
bool holds_earlier_run(const std::string& dir);

// True when `dir` holds nothing but `haptic detect`'s files (boxes.json, keypoints.json,
// detect.mp4), or, with `under_inputs`, nothing but an inputs/ folder of them: the detection a
// failed run kept (RunOutputFolder::keep_inputs).
bool holds_detection(const std::string& dir, bool under_inputs);

// Whose outputs a folder is for: a non-empty folder holding that command's earlier outputs is
// replaced, any other is refused without --force (a run's folder is foreign to detect).
enum class FolderFor {
  Run,     // haptic run / demo: an earlier run, or a failed run's kept detection
  Detect,  // haptic detect: its own earlier outputs
};

class RunOutputFolder {
 public:
  RunOutputFolder(const std::string& out, bool force, FolderFor for_ = FolderFor::Run);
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
  // A run that failed after its hand tracker wrote staging()/inputs/: keeps that detection
  // where the user can look at it or pass it back with --boxes, and returns where. DIR/inputs/
  // when DIR has nothing to lose (absent, empty or an earlier kept detection: the staging
  // folder, holding only inputs/, is committed); beside DIR as DIR.detection/inputs/ when DIR
  // holds an earlier run, which stays as it was; "" when neither may be written.
  std::string keep_inputs();
  // `boxes` when it lies outside DIR/inputs/; else (the detection a failed run kept, passed back
  // with --boxes) DIR/inputs/ is copied into the staging folder, since DIR is replaced at the
  // end, and the copy of `boxes` is returned.
  std::string carry_inputs(const std::string& boxes);

 private:
  std::string final_, staging_;
  bool committed_ = false;
};

}  // namespace haptic
