"""`haptic batch` end to end on short synthetic videos (issue 9): a manifest with a missing video
and a malformed boxes file runs to completion with both in failures.json; every video's files
are byte for byte what `haptic run` (here: `haptic demo`, which calls it) writes; a second run
skips complete videos; a run killed with SIGKILL and restarted ends with the same bytes as an
uninterrupted run and never shows a half-written folder; two shards cover the manifest exactly
once and --merge gathers them.
"""
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

from batch_outputs import compared_files, differing

HAPTIC = os.environ.get("HAPTIC_BIN")
failures = []

# Byte-stable outputs; summary.json holds timings and .done their hashes. The Vulkan backend
# gives the same bits whatever the grouping; the cpu backend only run to run (a clip batched with
# others is a product over more rows, summed differently), so every byte comparison here runs on
# Vulkan (lavapipe on this machine).
FRAMES = 4  # one window of 4 frames a video (--window 4): the least device time per video


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def run(args, timeout=600):
    return subprocess.run([HAPTIC] + args, capture_output=True, text=True, timeout=timeout)


def same_outputs(a, b, what):
    fa, fb = compared_files(a, top_only=True), compared_files(b, top_only=True)
    check(fa == fb and len(fa) >= 3, f"{what}: same files ({fa} vs {fb})")
    diff = differing(a, b, [f for f in fa if f in fb])
    check(not diff, f"{what}: byte for byte {'(differ: ' + ', '.join(diff) + ')' if diff else ''}")


def folder_is_whole(d):
    done = os.path.join(d, ".done")
    if not os.path.isfile(done):
        return False
    listed = json.load(open(done))["files"]
    return all(os.path.isfile(os.path.join(d, e["name"])) and os.path.getsize(os.path.join(d, e["name"])) == e["bytes"]
               for e in listed) and {e["name"] for e in listed} == set(os.listdir(d)) - {".done"}


def video_dirs(out):
    return sorted(n for n in os.listdir(out) if os.path.isdir(os.path.join(out, n)) and not n.startswith("."))


def main():
    if not HAPTIC or not os.path.exists(HAPTIC):
        print("SKIP: HAPTIC_BIN not set")
        return 77
    tmp = tempfile.mkdtemp(prefix="haptic_batch_")
    try:
        return body(tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def body(tmp):
    t_start = time.time()
    for seed in (1, 2, 3, 4):
        # demo1 is the `haptic run` reference, on the batch's backend; the others only make inputs.
        r = run(["demo", "--frames", str(FRAMES), "--window", str(FRAMES), "--seed", str(seed),
                 "--out", os.path.join(tmp, f"demo{seed}"), "--backend", "vulkan" if seed == 1 else "cpu",
                 "--no-videos", "-q"])
        if r.returncode != 0:
            print(r.stdout, r.stderr)
            check(False, f"haptic demo --seed {seed}")
            return 1
    print(f"inputs made in {time.time() - t_start:.1f} s")
    weights = os.path.join(tmp, "demo1", "inputs", "demo_weights.safetensors")
    with open(os.path.join(tmp, "malformed.json"), "w") as f:
        f.write('{"tracks": [{"id": "right", "side": "right", "boxes": [[1, 2, 3]')
    # A video cut short (an MJPG AVI whose header declares its frames, cut in half): its failure
    # names the video and the frame where decoding stopped, not the boxes (issue 15).
    import cv2
    cap = cv2.VideoCapture(os.path.join(tmp, "demo1", "inputs", "demo_input.mp4"))
    frames_bgr = []
    while True:
        ok, fr = cap.read()
        if not ok:
            break
        frames_bgr.append(fr)
    avi = os.path.join(tmp, "whole.avi")
    wr = cv2.VideoWriter(avi, cv2.VideoWriter_fourcc(*"MJPG"), 12, (frames_bgr[0].shape[1], frames_bgr[0].shape[0]))
    for fr in frames_bgr:
        wr.write(fr)
    wr.release()
    raw = open(avi, "rb").read()
    open(os.path.join(tmp, "cut.avi"), "wb").write(raw[: len(raw) // 2])
    manifest = os.path.join(tmp, "videos.txt")
    with open(manifest, "w") as f:
        f.write("# two broken entries among four good ones\n"
                "demo1/inputs/demo_input.mp4 demo1/inputs/demo_boxes.json\n"
                "demo2/inputs/demo_input.mp4 demo2/inputs/demo_boxes.json\n"
                "missing/nothing.mp4 demo1/inputs/demo_boxes.json broken_missing\n"
                "demo3/inputs/demo_input.mp4 malformed.json broken_boxes\n"
                "\n"
                "demo3/inputs/demo_input.mp4 demo3/inputs/demo_boxes.json three 300 300 64 48\n"
                "demo4/inputs/demo_input.mp4 demo4/inputs/demo_boxes.json\n"
                "cut.avi demo1/inputs/demo_boxes.json broken_cut\n")
    good = ["demo_input", "demo_input-2", "three", "demo_input-3"]
    broken = ["broken_missing", "broken_boxes", "broken_cut"]
    common = ["--manifest", manifest, "--weights", weights, "--window", str(FRAMES), "--no-videos"]
    vk = common + ["--backend", "vulkan"]

    # 1. Uninterrupted, windows of several videos grouped into one call.
    A = os.path.join(tmp, "A")
    t0 = time.time()
    r = run(["batch", "--out", A, "--jobs", "2", "--batch-clips", "8"] + vk)
    check(r.returncode == 0, f"batch runs to completion despite the broken entries (rc {r.returncode})")
    print(f"batch A: {time.time() - t0:.1f} s")
    if r.returncode != 0:
        print(r.stdout, r.stderr)
        return 1
    check("frames/s" in r.stderr and "FAILED broken_missing" in r.stderr, "progress and failures on stderr")
    fl = json.load(open(os.path.join(A, "failures.json")))
    check(sorted(e["name"] for e in fl) == sorted(broken), f"failures.json lists the broken entries: {fl}")
    by_name = {e["name"]: e for e in fl}
    if "broken_missing" in by_name:
        check("nothing.mp4" in by_name["broken_missing"]["error"] and by_name["broken_missing"]["where"].endswith(":4"),
              f"the missing video's error names the file and the line: {by_name['broken_missing']}")
    if "broken_boxes" in by_name:
        check("malformed.json" in by_name["broken_boxes"]["error"], f"the bad boxes' error names the file: {by_name['broken_boxes']}")
    if "broken_cut" in by_name:
        e = by_name["broken_cut"]["error"]
        check("cut.avi" in e and "decoding stopped at frame" in e and "declares" in e,
              f"the cut video's failure names the video and the frame where decoding stopped: {e}")
    s = json.load(open(os.path.join(A, "summary.json")))
    check(s["videos"] == {"in_shard": 7, "done": 4, "complete": 0, "failed": 3}, f"summary counts {s['videos']}")
    check(s["frames"] == 4 * FRAMES, f"summary frames {s['frames']}")
    for k in ("batch", "decode", "preprocess", "device", "write"):
        check(s["frames_per_second"][k] > 0, f"summary frames/s {k} = {s['frames_per_second'][k]:.2f}")
    check(s["mean_clips_per_call"] > 2, f"windows of several videos shared calls ({s['mean_clips_per_call']:.2f} clips)")
    check(video_dirs(A) == sorted(good), f"one folder per good video: {video_dirs(A)}")
    check(all(folder_is_whole(os.path.join(A, n)) for n in good), "every folder is whole with its .done")
    check(not os.listdir(os.path.join(A, ".partial")) if os.path.isdir(os.path.join(A, ".partial")) else True,
          "no staging folder left")
    # The first video with the demo's weights is exactly the demo's own `haptic run`.
    same_outputs(os.path.join(A, "demo_input"), os.path.join(tmp, "demo1"), "batch vs haptic run (demo1)")
    run_summary = json.load(open(os.path.join(tmp, "demo1", "summary.json")))
    vid_summary = json.load(open(os.path.join(A, "demo_input", "summary.json")))
    check(set(vid_summary) == set(run_summary) - {"demo"}, "per-video summary.json has haptic run's keys")
    track_json = [f for f in compared_files(os.path.join(A, "three"), top_only=True) if f.endswith(".json")][0]
    t = json.load(open(os.path.join(A, "three", track_json)))
    check(abs(t["intrinsics"]["fx"] - 300) < 1e-6 and abs(t["intrinsics"]["cy"] - 48) < 1e-6,
          f"the manifest's intrinsics reach the outputs: {t['intrinsics']}")

    # 2. Again: everything complete is skipped, nothing rewritten.
    mtimes = {n: os.path.getmtime(os.path.join(A, n, ".done")) for n in good}
    r = run(["batch", "--out", A] + vk)
    s = json.load(open(os.path.join(A, "summary.json")))
    check(r.returncode == 0 and s["videos"]["complete"] == 4 and s["videos"]["done"] == 0,
          f"second run skips complete videos: {s['videos']}")
    check(all(os.path.getmtime(os.path.join(A, n, ".done")) == mtimes[n] for n in good), "complete folders untouched")

    # 3. Killed half way, then restarted: the same bytes as the uninterrupted run.
    B = os.path.join(tmp, "B")
    p = subprocess.Popen([HAPTIC, "batch", "--out", B, "--jobs", "1", "--batch-clips", "1", "-q"] + vk,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while time.time() < deadline and p.poll() is None:
        if os.path.isdir(B) and any(os.path.isfile(os.path.join(B, n, ".done")) for n in good):
            break
        time.sleep(0.005)
    killed = p.poll() is None
    if killed:
        p.send_signal(signal.SIGKILL)
    p.wait()
    at_kill = [n for n in video_dirs(B)] if os.path.isdir(B) else []
    check(killed and 0 < len(at_kill) < len(good), f"killed half way ({len(at_kill)} of {len(good)} videos finished)")
    check(all(folder_is_whole(os.path.join(B, n)) for n in at_kill), "no half-written folder after SIGKILL")
    r = run(["batch", "--out", B, "--jobs", "1", "--batch-clips", "1"] + vk)
    s = json.load(open(os.path.join(B, "summary.json")))
    check(r.returncode == 0 and s["videos"]["complete"] == len(at_kill) and s["videos"]["done"] == 4 - len(at_kill),
          f"restart computes only the rest: {s['videos']}")
    for n in good:
        same_outputs(os.path.join(A, n), os.path.join(B, n), f"killed+restarted vs uninterrupted: {n}")

    # 4. Two shards: each entry exactly once; --merge gathers them. Coverage only, so on the
    # faster cpu backend (the completion fingerprint leaves the backend out).
    C = os.path.join(tmp, "C")
    names = []
    for i in (0, 1):
        r = run(["batch", "--out", C, "--shard", f"{i}/2", "-q", "--backend", "cpu"] + common)
        check(r.returncode == 0, f"shard {i}/2 (rc {r.returncode})")
        s = json.load(open(os.path.join(C, f"summary.shard-{i}-of-2.json")))
        names += [e["name"] for e in s["list"]]
        check(os.path.exists(os.path.join(C, f"failures.shard-{i}-of-2.json")), f"failures.shard-{i}-of-2.json")
    check(sorted(names) == sorted(good + broken), f"the shards cover the manifest exactly once: {sorted(names)}")
    check(video_dirs(C) == sorted(good), "shards made every good folder")
    r = run(["batch", "--merge", "--out", C, "--manifest", manifest])
    check(r.returncode == 0, f"merge (rc {r.returncode}: {r.stderr.strip()})")
    m = json.load(open(os.path.join(C, "summary.json")))
    mf = json.load(open(os.path.join(C, "failures.json")))
    check(m["videos"]["done"] == 4 and m["videos"]["failed"] == 3 and m["shards"]["missing"] == [],
          f"merged counts {m['videos']}, shards {m['shards']}")
    check(sorted(e["name"] for e in mf) == sorted(broken), "merged failures")
    check(sorted(m["incomplete"]) == sorted(broken), f"merge lists the videos still to do: {m['incomplete']}")
    check(all(folder_is_whole(os.path.join(C, n)) for n in good), "shard folders whole")

    # 5. --force recomputes; bad manifests fail with the line.
    one = os.path.join(tmp, "one.txt")
    with open(one, "w") as f:
        f.write("demo1/inputs/demo_input.mp4 demo1/inputs/demo_boxes.json\n")
    before = os.path.getmtime(os.path.join(A, "demo_input", ".done"))
    r = run(["batch", "--out", A, "--force", "-q", "--manifest", one, "--weights", weights, "--backend", "vulkan",
             "--window", str(FRAMES), "--no-videos"])
    s = json.load(open(os.path.join(A, "summary.json")))
    check(r.returncode == 0 and s["videos"]["done"] == 1, f"--force recomputes: {s['videos']}")
    same_outputs(os.path.join(A, "demo_input"), os.path.join(tmp, "demo1"), "after --force")
    check(os.path.getmtime(os.path.join(A, "demo_input", ".done")) != before, "--force rewrote the folder")
    bad = os.path.join(tmp, "bad.txt")
    with open(bad, "w") as f:
        f.write("demo1/inputs/demo_input.mp4 demo1/inputs/demo_boxes.json\nonly_a_video.mp4 b.json x 1\n")
    r = run(["batch", "--out", os.path.join(tmp, "D"), "--manifest", bad, "--weights", weights])
    check(r.returncode != 0 and "bad.txt:2" in r.stderr, f"a bad manifest names its line: {r.stderr.strip()}")
    r = run(["batch", "--out", os.path.join(tmp, "D"), "--manifest", manifest, "--weights", weights, "--shard", "2/2"])
    check(r.returncode != 0 and "--shard '2/2'" in r.stderr, f"a bad shard is refused: {r.stderr.strip()}")
    print(f"total {time.time() - t_start:.1f} s")
    if failures:
        print(f"{len(failures)} failure(s)")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
