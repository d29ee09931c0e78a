#include "host/batch/batch_runner.h"

#include "host/batch/batch_progress.h"
#include "host/batch/bounded_queue.h"
#include "host/batch/fitting_call.h"
#include "host/batch/video_dir.h"
#include "host/batch/video_lock.h"
#include "host/file_hash.h"
#include "host/video_source.h"
#include "model/io/array.h"

#include <atomic>
#include <chrono>
#include <exception>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

namespace haptic {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// One video on its way through the stages. The worker fills plan and outs' shape before its
// first window is queued; the device thread fills outs; the writer reads it all once the last
// window is in (each hand-over goes through a queue, which orders the accesses).
struct Job {
  size_t record = 0;  // index into BatchResult::videos
  ManifestEntry entry;
  RunOptions opts;
  nlohmann::json fingerprint;
  VideoPlan plan;
  std::vector<std::vector<ClipOut>> outs;  // [track][window]
  StageTimes times;
  Clock::time_point start;
  size_t windows_left = 0;  // device thread only
  std::atomic<int64_t> frames_reported{0};  // written by the device thread
  std::atomic<bool> failed{false};
  // Held from the worker's start on the video until its commit or failure; any thread may let
  // it go, so through release_lock().
  std::unique_ptr<VideoLock> lock;
  std::mutex lock_mu;
};

// A failed video's staging folder is of no use to anyone: thrown away while the lock still
// keeps others out, then the lock goes.
void release_lock(Job& job, const std::string& out, bool discard) {
  std::lock_guard<std::mutex> g(job.lock_mu);
  if (!job.lock) return;
  if (discard) discard_staging(out, job.entry.name);
  job.lock->release();
  job.lock.reset();
}

struct WindowItem {
  std::shared_ptr<Job> job;
  size_t window = 0;
  std::vector<ClipTensors> clips;
};

std::string video_size(const std::string& path) {
  std::error_code ec;
  if (fs::is_regular_file(path, ec)) return std::to_string(fs::file_size(path, ec));
  if (fs::is_directory(path, ec)) {
    uint64_t n = 0, bytes = 0;
    for (const auto& e : fs::directory_iterator(path, ec))
      if (e.is_regular_file()) ++n, bytes += e.file_size();
    return std::to_string(n) + " files, " + std::to_string(bytes) + " bytes";
  }
  return "missing";
}

}  // namespace

CameraCli entry_camera(const ManifestEntry& e, const BatchOptions& o) {
  CameraCli c = e.camera;
  if (!e.camera_motion_given && c.poses.empty()) c.motion = o.camera_motion;
  return c;
}

RunOptions entry_options(const ManifestEntry& e, const BatchOptions& o, const std::string& out) {
  RunOptions r = o.run;
  r.video = e.video;
  r.boxes = e.boxes;
  r.out = out;
  r.camera = to_camera_input(entry_camera(e, o));
  r.quiet = true;  // warnings are collected and reported through the batch's progress
  if (e.intrinsics.fx) r.intrinsics.fx = e.intrinsics.fx;
  if (e.intrinsics.fy) r.intrinsics.fy = e.intrinsics.fy;
  if (e.intrinsics.cx) r.intrinsics.cx = e.intrinsics.cx;
  if (e.intrinsics.cy) r.intrinsics.cy = e.intrinsics.cy;
  return r;
}

nlohmann::json video_fingerprint(const ManifestEntry& e, const BatchOptions& o) {
  const RunOptions r = entry_options(e, o, "");
  const auto opt = [](const std::optional<float>& v) { return v ? nlohmann::json(*v) : nlohmann::json(); };
  nlohmann::json f = o.model_fingerprint;
  f["video"] = e.video;
  f["video_size"] = video_size(e.video);
  f["boxes"] = e.boxes;
  std::error_code ec;
  if (e.boxes.empty())
    f["detector"] = o.detector_fingerprint;
  else
    f["boxes_fnv1a64"] = fs::is_regular_file(e.boxes, ec) ? file_hash_fnv1a64(e.boxes) : "missing";
  f["uplift"] = r.uplift == Uplift::Haptic ? "haptic" : "weak2full";
  f["box_smoothing"] = r.smoothing == BoxSmoothing::Official ? "official" : "none";
  f["box_scale"] = r.box_scale;
  // Only when given: the default's fingerprint stays that of the batches done before the option.
  if (r.min_track_frames != kMinTrackFrames) f["min_track_frames"] = r.min_track_frames;
  f["window"] = r.window;
  f["video_size"] = r.video_size;
  f["skip_bad_images"] = r.skip_bad_images;
  f["intrinsics"] = {opt(r.intrinsics.fx), opt(r.intrinsics.fy), opt(r.intrinsics.cx), opt(r.intrinsics.cy)};
  f["videos"] = r.videos;
  // Only a video with a camera input has the key, so folders made before the camera fields
  // existed (all without one) stay complete.
  if (const CameraCli c = entry_camera(e, o); !c.poses.empty() || c.motion != "none") {
    nlohmann::json cam = {{"motion", c.motion}};
    if (!c.poses.empty()) {
      cam.update({{"poses", c.poses}, {"format", c.format}, {"match", c.match}, {"scale", c.scale},
                  {"t0", c.t0 ? nlohmann::json(*c.t0) : nlohmann::json()},
                  {"poses_fnv1a64", fs::is_regular_file(c.poses, ec) ? file_hash_fnv1a64(c.poses) : "missing"}});
    }
    f["camera"] = cam;
  }
  return f;
}

BatchResult run_batch(const std::vector<ManifestEntry>& entries, const BatchOptions& o, Network& net,
                      const ManoModel& mano) {
  const auto t_start = Clock::now();
  BatchResult res;
  res.device_name = net.device_name();
  std::vector<std::shared_ptr<Job>> pending;
  std::vector<std::string> notes;
  for (const auto& e : entries) {
    VideoRecord rec;
    rec.name = e.name;
    rec.video = e.video;
    rec.boxes = e.boxes;
    rec.where = e.where;
    rec.camera = describe_camera(entry_camera(e, o));
    auto job = std::make_shared<Job>();
    job->record = res.videos.size();
    job->entry = e;
    job->fingerprint = video_fingerprint(e, o);
    rec.fingerprint = job->fingerprint;
    const std::string final_dir = (fs::path(o.out) / e.name).string();
    std::string why;
    const DoneState st = o.force ? DoneState::Missing : check_done_marker(final_dir, job->fingerprint, &why);
    if (st == DoneState::Complete) {
      rec.status = "complete";
      res.videos.push_back(rec);
      continue;
    }
    if (st == DoneState::Changed || st == DoneState::Damaged)
      notes.push_back(e.name + ": recomputing: " + why);
    // Its staging is looked at only once its lock is held (worker), since another live
    // process may be writing there now.
    job->opts = entry_options(e, o, staging_dir(o.out, e.name));
    job->opts.final_out = final_dir;
    res.videos.push_back(rec);
    pending.push_back(std::move(job));
  }

  BatchProgress progress(int(pending.size()), o.quiet);
  if (const size_t done = res.videos.size() - pending.size())
    progress.note(std::to_string(done) + " video(s) already complete in " + o.out + " (--force recomputes)");
  for (const auto& n : notes) progress.note(n);

  const int jobs = std::max(1, o.jobs);
  size_t max_clips = size_t(std::max(1, o.max_clips));  // lowered where the device's memory is short
  BoundedQueue<WindowItem> windows(std::max<size_t>(2 * size_t(jobs), max_clips + size_t(jobs)));
  BoundedQueue<std::shared_ptr<Job>> finished(1 << 20);
  std::mutex mu;  // res.videos' fields of running jobs and the stage sums
  const ModelConfig& cfg = net.config();

  const auto fail = [&](Job& job, const std::string& what) {
    job.failed = true;
    {
      std::lock_guard<std::mutex> lock(mu);
      VideoRecord& r = res.videos[job.record];
      r.status = "failed";
      r.error = what;
    }
    progress.video_failed(job.entry.name, what, job.plan.frames ? job.plan.frames - job.frames_reported : -1);
  };

  // The video's lock, before anything of it is read or written. False when the video is not
  // this process's to compute: another live process holds it, or has completed it since the
  // scan above.
  std::atomic<bool> lock_warned{false};
  const auto take_lock = [&](Job& job) {
    const std::string& name = job.entry.name;
    std::string holder, skip;
    try {
      std::unique_ptr<VideoLock> l = VideoLock::try_take(o.out, name, &holder);
      if (!l) {
        std::lock_guard<std::mutex> lock(mu);
        VideoRecord& r = res.videos[job.record];
        r.status = "held";
        r.held_by = holder;
        skip = "held by " + holder + ", which computes it";
      } else {
        if (!l->warning().empty() && !lock_warned.exchange(true)) progress.note("warning: " + l->warning());
        std::string why;
        if (!o.force && check_done_marker((fs::path(o.out) / name).string(), job.fingerprint, &why) ==
                            DoneState::Complete) {
          l->release();
          std::lock_guard<std::mutex> lock(mu);
          res.videos[job.record].status = "complete";
          skip = "completed by another process meanwhile";
        } else {
          discard_staging(o.out, name);  // a dead holder's, if any: the lock is ours now
          std::lock_guard<std::mutex> g(job.lock_mu);
          job.lock = std::move(l);
        }
      }
    } catch (const std::exception& e) {
      fail(job, e.what());
      return false;
    }
    if (skip.empty()) return true;
    progress.video_skipped(name, skip);
    return false;
  };

  // Workers: open, plan, decode and preprocess, one video at a time each.
  std::atomic<size_t> next{0};
  std::atomic<int> live{jobs};
  std::atomic<bool> stopping{false};
  const auto worker = [&] {
    for (size_t i; !stopping && (i = next.fetch_add(1)) < pending.size();) {
      Job& job = *pending[i];
      job.start = Clock::now();
      StageTimes t;
      if (!take_lock(job)) continue;
      try {
        auto t0 = Clock::now();
        if (job.opts.boxes.empty()) {
          if (!o.detector) throw InputError(job.entry.where + ": no boxes, and no hand tracker to find them");
          const detect::DetectedInputs in =
              o.detector->detect(job.opts.video, (fs::path(job.opts.out) / "inputs").string(), true);
          job.opts.boxes = in.boxes;
          job.opts.boxes_detected = true;
          job.opts.summary_extra["detection"] = in.summary;
          t.decode += since(t0);
          t0 = Clock::now();
        }
        VideoSource video(job.opts.video, job.opts.skip_bad_images);  // counts the frames by decoding it
        t.decode += since(t0);
        t0 = Clock::now();
        job.plan = plan_video(job.opts, cfg, video);
        t.preprocess += since(t0);
        job.outs.assign(job.plan.tracks.size(), std::vector<ClipOut>(job.plan.windows.size()));
        job.windows_left = job.plan.windows.size();
        progress.planned(job.plan.frames);
        for (const auto& w : job.plan.skipped) progress.note(job.entry.name + ": warning: " + w);
        for (const auto& w : job.plan.warnings) progress.note(job.entry.name + ": warning: " + w);
        WindowProducer producer(job.plan, video, job.opts.video);
        for (size_t w = 0; w < producer.windows(); ++w) {
          std::vector<ClipTensors> clips = producer.produce(w, t);
          // The decode/preprocess sums of the video are complete before its last window
          // reaches the device thread, and so before the writer reads them.
          if (w + 1 == producer.windows()) {
            job.times.decode = t.decode;
            job.times.preprocess = t.preprocess;
            for (const auto& [f, why] : video.bad_frames()) {
              job.plan.bad_frames.push_back(f);
              job.plan.skipped.push_back("frame " + std::to_string(f) + " skipped: " + why);
            }
          }
          if (!windows.push(WindowItem{pending[i], w, std::move(clips)})) {
            stopping = true;  // the device failed: the batch ends
            break;
          }
        }
      } catch (const std::exception& e) {
        job.times.decode = t.decode;
        job.times.preprocess = t.preprocess;
        fail(job, e.what());
      }
      // Failed here or on the device thread meanwhile: none of its windows will be written.
      if (job.failed) release_lock(job, o.out, true);
      std::lock_guard<std::mutex> lock(mu);
      res.decode += t.decode;
      res.preprocess += t.preprocess;
    }
    if (--live == 0) windows.close();
  };

  // Writer: lift, write into the staging folder, mark complete, commit.
  const auto writer = [&] {
    while (auto item = finished.pop()) {
      Job& job = **item;
      auto t0 = Clock::now();
      try {
        RunResult r;
        r.tracks = assemble_tracks(job.plan, job.outs, job.opts.uplift, mano, cfg);
        r.skipped = job.plan.skipped;
        r.frames = job.plan.frames;
        r.T = job.plan.T;
        r.fps = job.plan.fps;
        r.camera = job.plan.camera;
        r.times = job.times;
        r.times.uplift = since(t0);
        write_outputs(job.opts, r, res.device_name, o.backend);
        write_done_marker(job.opts.out, job.fingerprint);
        commit_video_dir(job.opts.out, (fs::path(o.out) / job.entry.name).string());
        release_lock(job, o.out, false);
        const double secs = since(job.start);
        {
          std::lock_guard<std::mutex> lock(mu);
          VideoRecord& rec = res.videos[job.record];
          rec.status = "done";
          rec.frames = job.plan.frames;
          rec.tracks = int(r.tracks.size());
          rec.seconds = secs;
          res.frames += job.plan.frames;
          res.write += since(t0);
        }
        progress.video_done(job.entry.name, job.plan.frames, int(r.tracks.size()), secs);
      } catch (const std::exception& e) {
        {
          std::lock_guard<std::mutex> lock(mu);
          res.write += since(t0);
        }
        fail(job, e.what());
        release_lock(job, o.out, true);
      }
      job.outs.clear();  // the slots' meshes are the bulk of a finished video's memory
    }
  };

  std::vector<std::thread> threads;
  std::thread write_thread(writer);
  for (int k = 0; k < jobs; ++k) threads.emplace_back(worker);

  std::exception_ptr device_error;
  try {
    std::optional<WindowItem> carry;
    for (;;) {
      std::vector<WindowItem> group;
      size_t clips = 0;
      std::optional<WindowItem> first = carry ? std::move(carry) : windows.pop();
      carry.reset();
      if (!first) break;
      clips += first->clips.size();
      group.push_back(std::move(*first));
      while (clips < max_clips) {
        auto more = windows.try_pop();
        if (!more) break;
        if (clips + more->clips.size() > max_clips) {
          carry = std::move(more);
          break;
        }
        clips += more->clips.size();
        group.push_back(std::move(*more));
      }
      // A video that failed while its earlier windows were queued is dropped here, and so is
      // one whose windows alone are too large for the device (the call would fail and leave the
      // device's recorder unusable for the videos after it).
      std::vector<WindowItem> live_items;
      std::vector<const ClipTensors*> ptrs;
      for (auto& it : group) {
        if (!it.job->failed && o.device_buffer_limit && it.clips.size() > size_t(o.device_clip_limit))
          fail(*it.job, it.job->opts.video + ": a window of its " + std::to_string(it.clips.size()) +
                            " tracks needs more than the device's largest buffer (" +
                            std::to_string(o.device_buffer_limit >> 20) + " MiB, maxStorageBufferRange); "
                            "the device takes at most " + std::to_string(o.device_clip_limit) + " tracks");
        if (!it.job->failed) {
          for (const auto& c : it.clips) ptrs.push_back(&c);
          live_items.push_back(std::move(it));
        }
      }
      if (ptrs.empty()) continue;
      const int T = live_items.front().job->plan.T;
      auto t0 = Clock::now();
      std::vector<ClipOut> outs = run_clips_fitting(net, mano, ptrs, T, max_clips, o.quiet);
      const double dt = since(t0);
      res.device += dt;
      ++res.device_calls;
      res.clips += int64_t(ptrs.size());
      size_t k = 0;
      for (auto& it : live_items) {
        Job& job = *it.job;
        job.times.network += dt * double(it.clips.size()) / double(ptrs.size());
        for (size_t b = 0; b < it.clips.size(); ++b) job.outs[b][it.window] = std::move(outs[k++]);
        const auto& frames = job.plan.windows[it.window].frames;
        const int64_t reached = std::min<int64_t>(*std::max_element(frames.begin(), frames.end()) + 1,
                                                  job.plan.frames);
        progress.frames_done(reached - job.frames_reported);
        job.frames_reported = reached;
        if (--job.windows_left == 0) finished.push(it.job);
      }
    }
  } catch (...) {
    device_error = std::current_exception();
    windows.close();
  }
  for (auto& t : threads) t.join();
  finished.close();
  write_thread.join();
  // A video failed on the device thread after its worker was done with it still holds its lock.
  for (const auto& job : pending)
    if (job->failed) release_lock(*job, o.out, true);
  progress.finish();
  if (device_error) std::rethrow_exception(device_error);
  res.wall = since(t_start);
  return res;
}

}  // namespace haptic
