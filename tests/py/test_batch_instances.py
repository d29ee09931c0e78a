"""Several `haptic batch` processes on one manifest and one output folder (issue 27). Before the
per-video locks, two processes started together shared `.partial/<name>/`, one's writes failed
and the last report said all four videos failed. Now, on the cpu backend:
1. two processes started together on 4 short videos: exactly one whole folder per video, each
   computed by one process only, bit for bit those of one run alone; no staging left, no video
   reported failed, and the report that stays lists every video once;
   (and the single run is bit for bit `haptic run`'s, on the cpu backend as on Vulkan);
2. a video whose lock a live process holds is skipped and reported "held" (not failed), and a
   video whose holder died (lock free, its staging folder left) is taken over, the dead one's
   staging thrown away.
"""
import fcntl
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

from batch_outputs import compared_files, differing

HAPTIC = os.environ.get("HAPTIC_BIN")
failures = []
FRAMES = 8


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def run(args, timeout=600):
    return subprocess.run([HAPTIC] + args, capture_output=True, text=True, timeout=timeout)


def same_outputs(a, b, what, top_only=False):
    fa, fb = compared_files(a, top_only), compared_files(b, top_only)
    check(fa == fb and len(fa) >= 3, f"{what}: same files ({len(fa)} vs {len(fb)})")
    diff = differing(a, b, [f for f in fa if f in fb])
    check(not diff, f"{what}: bit for bit{' (differ: ' + ', '.join(diff) + ')' if diff else ''}")


def folder_is_whole(d):
    done = os.path.join(d, ".done")
    if not os.path.isfile(done):
        return False
    listed = json.load(open(done))["files"]
    return all(os.path.getsize(os.path.join(d, e["name"])) == e["bytes"] for e in listed if
               os.path.isfile(os.path.join(d, e["name"]))) and \
        {e["name"] for e in listed} == {f for f in os.listdir(d) if os.path.isfile(os.path.join(d, f))} - {".done"}


def leftovers(out):
    """Anything the processes leave that is not a video folder or a report."""
    left = []
    for n in os.listdir(out):
        if n.startswith(".") or ".tmp" in n or "probe" in n:
            left.append(n)
    return sorted(left)


def main():
    if not HAPTIC or not os.path.exists(HAPTIC):
        print("SKIP: HAPTIC_BIN not set")
        return 77
    tmp = tempfile.mkdtemp(prefix="haptic_instances_")
    try:
        return body(tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def body(tmp):
    t_start = time.time()
    for seed in (1, 2, 3, 4):
        r = run(["demo", "--frames", str(FRAMES + seed), "--window", "4", "--seed", str(seed),
                 "--out", os.path.join(tmp, f"demo{seed}"), "--backend", "cpu", "--no-videos", "-q"])
        if r.returncode != 0:
            print(r.stdout, r.stderr)
            check(False, f"haptic demo --seed {seed}")
            return 1
    weights = os.path.join(tmp, "demo1", "inputs", "demo_weights.safetensors")
    manifest = os.path.join(tmp, "videos.txt")
    names = ["a", "b", "c", "d"]
    with open(manifest, "w") as f:
        for seed, n in zip((1, 2, 3, 4), names):
            f.write(f"demo{seed}/inputs/demo_input.mp4 demo{seed}/inputs/demo_boxes.json {n}\n")
    common = ["batch", "--manifest", manifest, "--weights", weights, "--backend", "cpu", "--window", "4",
              "--no-videos", "--jobs", "2"]

    # The reference: one process alone.
    ref = os.path.join(tmp, "ref")
    t0 = time.time()
    r = run(common + ["--out", ref])
    check(r.returncode == 0, f"one process alone (rc {r.returncode})")
    print(f"one process: {time.time() - t0:.1f} s")
    # `haptic demo` runs `haptic run` on its video: with the demo's own weights, video, boxes and
    # window, the batch's folder is bit for bit that run's on the cpu backend too (one window
    # per call, the default there: the same calls).
    same_outputs(os.path.join(ref, "a"), os.path.join(tmp, "demo1"), "a: batch vs haptic run (cpu backend)",
                 top_only=True)  # the demo's folder also holds its inputs/

    # 1. Two processes started together on one folder.
    out = os.path.join(tmp, "two")
    t0 = time.time()
    procs = [subprocess.Popen([HAPTIC] + common + ["--out", out], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(2)]
    res = [p.communicate(timeout=600) for p in procs]
    print(f"two processes together: {time.time() - t0:.1f} s")
    for k, (p, (so, se)) in enumerate(zip(procs, res)):
        check(p.returncode == 0, f"process {k} ends with 0 (rc {p.returncode})")
        check("FAILED" not in se and "cannot" not in se, f"process {k} reports no failure: {se.strip()[-400:]}")
    done_lines = [l for (_, se) in res for l in se.splitlines() if l.startswith("haptic batch: done ")]
    for n in names:
        k = sum(1 for l in done_lines if l.startswith(f"haptic batch: done {n}:"))
        check(k == 1, f"{n}: computed by exactly one process ({k})")
    dirs = sorted(d for d in os.listdir(out) if os.path.isdir(os.path.join(out, d)) and not d.startswith("."))
    check(dirs == names, f"one folder per video: {dirs}")
    for n in names:
        check(folder_is_whole(os.path.join(out, n)), f"{n}: whole")
        same_outputs(os.path.join(out, n), os.path.join(ref, n), f"{n}: two processes vs one")
    check(leftovers(out) == [], f"no staging, lock, probe or temporary file left: {leftovers(out)}")
    fl = json.load(open(os.path.join(out, "failures.json")))
    check(fl == [], f"failures.json lists no video: {fl}")
    s = json.load(open(os.path.join(out, "summary.json")))
    listed = sorted(e["name"] for e in s["list"])
    check(listed == names, f"summary.json lists every video once: {listed}")
    check(all(e["status"] in ("done", "complete") for e in s["list"]) and s["videos"]["failed"] == 0 and
          s["videos"]["done"] + s["videos"]["complete"] == 4,
          f"summary.json: every video done or complete ({s['videos']})")

    # 2a. A live holder: the test takes c's lock itself, as another process would.
    out2 = os.path.join(tmp, "held")
    work = os.path.join(out2, ".partial", "c")
    os.makedirs(work)
    lock = open(os.path.join(work, ".lock"), "w")
    fcntl.flock(lock, fcntl.LOCK_EX)
    lock.write("host testhost pid 4242\n")
    lock.flush()
    # 2b. A dead holder of d: its staging folder is left, its lock file free.
    dead = os.path.join(out2, ".partial", "d", "deadhost.999999.0badc0de")
    os.makedirs(dead)
    open(os.path.join(dead, "right.npz"), "w").write("half written")
    open(os.path.join(out2, ".partial", "d", ".lock"), "w").write("host deadhost pid 999999\n")
    r = run(common + ["--out", out2])
    check(r.returncode == 0, f"a run beside a live holder ends with 0 (rc {r.returncode})")
    check("skipped c: held by host testhost pid 4242" in r.stderr, f"c is skipped, naming its holder: {r.stderr.strip()[-300:]}")
    s = json.load(open(os.path.join(out2, "summary.json")))
    st = {e["name"]: e for e in s["list"]}
    check(st["c"]["status"] == "held" and st["c"].get("held_by") == "host testhost pid 4242",
          f"summary.json: c held, by whom ({st['c']})")
    check(s["videos"].get("held") == 1 and s["videos"]["failed"] == 0, f"counts: {s['videos']}")
    check(json.load(open(os.path.join(out2, "failures.json"))) == [], "a held video is no failure")
    check(not os.path.exists(os.path.join(out2, "c")), "the held video is left to its holder")
    check(folder_is_whole(os.path.join(out2, "d")) and not os.path.exists(dead),
          "the dead holder's video is taken over, its staging thrown away")
    same_outputs(os.path.join(out2, "d"), os.path.join(ref, "d"), "d: taken over vs one run")
    check(os.path.isdir(work) and sorted(os.listdir(work)) == [".lock"], "the live holder's folder is untouched")
    fcntl.flock(lock, fcntl.LOCK_UN)
    lock.close()
    # The holder is gone (without finishing): the next run computes c; the report is whole.
    r = run(common + ["--out", out2])
    s = json.load(open(os.path.join(out2, "summary.json")))
    check(r.returncode == 0 and s["videos"]["done"] == 1 and s["videos"]["complete"] == 3 and "held" not in s["videos"],
          f"after the holder is gone, c is computed: {s['videos']}")
    same_outputs(os.path.join(out2, "c"), os.path.join(ref, "c"), "c: after its holder vs one run")
    check(leftovers(out2) == [], f"nothing left: {leftovers(out2)}")
    print(f"total {time.time() - t_start:.1f} s")
    if failures:
        print(f"{len(failures)} failure(s)")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
