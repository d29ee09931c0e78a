"""docs/batch.md's Slurm job array under a real Slurm (issue 27). tools/slurm_cluster.sh starts a
one-machine cluster (munge, slurmctld, slurmd on 127.0.0.1, a partition of 2 CPUs) in a scratch
folder; inside it this test submits the job-array script read out of docs/batch.md (the page's
text is what runs; only sbatch's own command-line options and --export set the array size, the
CPUs and the folders) as 3 shards over 6 short videos, one of them without boxes (the hand
tracker finds its hand). Mid-video, one task is stopped with `scancel --signal=KILL` and another
has its haptic process SIGKILLed (a node lost); both are requeued with `scontrol requeue`. Then
the page's merge line runs, and the union of the shards' folders must equal one plain
`haptic batch` over the same manifest bit for bit (cpu backend, one window per call: the
defaults), with every video once in the merged report and nothing left in .partial.

When Slurm cannot run here the test says why in one line: it fails with CI set, else it skips
(exit 77, which ctest shows as skipped), never silently."""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

from batch_outputs import compared_files, differing

HAPTIC = os.environ.get("HAPTIC_BIN")
SRC = os.environ.get("HAPTIC_SOURCE", os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
PY = sys.executable
failures = []
SHARDS = 3


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        failures.append(what)


def cannot_run(why):
    """Slurm is not available here: one line that says why; a failure on CI, a loud skip elsewhere."""
    if os.environ.get("CI"):
        print(f"FAIL: Slurm cannot run here: {why}")
        return 1
    print(f"SKIP: Slurm cannot run here: {why}")
    return 77


def sh(args, **kw):
    return subprocess.run(args, capture_output=True, text=True, timeout=kw.pop("timeout", 120), **kw)


def doc_blocks():
    """The job-array script and the merge line, as docs/batch.md writes them."""
    doc = open(os.path.join(SRC, "docs", "batch.md"), encoding="utf-8").read()
    sec = doc[doc.index("### Slurm job array"):doc.index("### Kubernetes Indexed Job")]
    blocks = re.findall(r"```bash\n(.*?)```", sec, re.S)
    return blocks[0], blocks[1]


def make_inputs(tmp):
    """data/videos.txt: 6 entries; index i goes to shard i % 3. The first two are the longest
    (the ones killed mid-video); entry 2 has no boxes (8 frames of the real hand clip, a folder
    of images)."""
    data = os.path.join(tmp, "data")
    os.makedirs(data)
    frames = {1: 24, 2: 24, 3: 6, 4: 6, 5: 6}
    for seed, n in frames.items():
        r = sh([HAPTIC, "demo", "--frames", str(n), "--seed", str(seed), "--out", os.path.join(data, f"demo{seed}"),
                "--backend", "cpu", "--no-videos", "-q"], timeout=600)
        if r.returncode != 0:
            raise RuntimeError(f"haptic demo --seed {seed}: {r.stderr}")
    import cv2
    cap = cv2.VideoCapture(os.path.join(SRC, "tests", "data", "hands", "asl_hand.mp4"))
    hand = os.path.join(data, "hand_frames")
    os.makedirs(hand)
    for k in range(8):
        ok, fr = cap.read()
        if not ok:
            raise RuntimeError("asl_hand.mp4: fewer than 8 frames")
        cv2.imwrite(os.path.join(hand, f"{k:03d}.png"), fr)
    d = lambda s: f"demo{s}/inputs/demo_input.mp4 demo{s}/inputs/demo_boxes.json"
    lines = [d(1) + " long0", d(2) + " long1", "hand_frames - hand", d(3) + " s3", d(4) + " s4", d(5) + " s5"]
    with open(os.path.join(data, "videos.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")
    names = [l.split()[-1] for l in lines]
    return data, os.path.join(data, "demo1", "inputs", "demo_weights.safetensors"), names


def main():
    if not HAPTIC or not os.path.exists(HAPTIC):
        print("SKIP: HAPTIC_BIN not set")
        return 77
    if len(sys.argv) > 1 and sys.argv[1] == "--inside":
        return inside(sys.argv[2])
    missing = [b for b in ("munged", "slurmctld", "slurmd", "sbatch", "scontrol") if not shutil.which(b, path=os.environ.get("PATH", "") + ":/usr/sbin:/sbin")]
    if missing:
        return cannot_run(f"{', '.join(missing)} not installed (Debian slurm-wlm and munge, tools/packages.txt)")
    tmp = tempfile.mkdtemp(prefix="haptic_slurm_")
    try:
        t0 = time.time()
        data, weights, names = make_inputs(tmp)
        print(f"inputs made in {time.time() - t0:.1f} s", flush=True)
        # The reference: one plain batch over the whole manifest, with the script's defaults.
        t0 = time.time()
        r = sh([HAPTIC, "batch", "--manifest", os.path.join(data, "videos.txt"), "--weights", weights,
                "--out", os.path.join(tmp, "ref"), "--jobs", "1", "-q"], timeout=600)
        check(r.returncode == 0, f"one plain batch (rc {r.returncode}) {r.stderr.strip()[-300:]}")
        print(f"one plain batch: {time.time() - t0:.1f} s", flush=True)
        env = dict(os.environ, PATH=os.environ.get("PATH", "") + ":/usr/sbin:/sbin")
        t0 = time.time()
        p = subprocess.run([os.path.join(SRC, "tools", "slurm_cluster.sh"), os.path.join(tmp, "cluster"), "--",
                            PY, os.path.abspath(__file__), "--inside", tmp], env=env, timeout=900,
                           stdout=sys.stdout, stderr=subprocess.PIPE, text=True)
        print(f"cluster session: {time.time() - t0:.1f} s", flush=True)
        if p.returncode == 3:  # the cluster did not start
            sys.stderr.write(p.stderr)
            why = [l for l in p.stderr.splitlines() if "slurm_cluster.sh: error:" in l]
            return cannot_run(why[-1] if why else "tools/slurm_cluster.sh exited 3")
        sys.stderr.write(p.stderr)
        if p.returncode not in (0, 1):
            check(False, f"the test inside the cluster ended with {p.returncode}")
        elif p.returncode == 1:
            failures.append("inside the cluster")
        if "processes left" in p.stderr:
            check(False, "tools/slurm_cluster.sh left processes behind")
        check(not os.path.exists(os.path.join(tmp, "cluster")), "the cluster's scratch folder is gone")
        if p.returncode == 0:
            compare(tmp, names)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if failures:
        print(f"{len(failures)} failure(s)")
        return 1
    return 0


def compare(tmp, names):
    ref, res = os.path.join(tmp, "ref"), os.path.join(tmp, "data", "results")
    dirs = sorted(d for d in os.listdir(res) if os.path.isdir(os.path.join(res, d)) and not d.startswith("."))
    check(dirs == sorted(names), f"one folder per video: {dirs}")
    for n in names:
        a, b = os.path.join(res, n), os.path.join(ref, n)
        fa, fb = compared_files(a) if os.path.isdir(a) else [], compared_files(b) if os.path.isdir(b) else []
        check(fa == fb and len(fa) >= 3, f"{n}: the same files as one plain batch ({len(fa)} vs {len(fb)})")
        diff = differing(a, b, [f for f in fa if f in fb])
        check(not diff, f"{n}: bit for bit{' (differ: ' + ', '.join(diff) + ')' if diff else ''}")
    check(os.path.isfile(os.path.join(res, "hand", "inputs", "boxes.json")), "the video without boxes kept its detection")
    left = sorted(n for n in os.listdir(res) if n.startswith(".") or ".tmp" in n or "probe" in n)
    check(left == [], f"nothing left beside the outputs (.partial, locks, probes): {left}")


def squeue_ids(job):
    r = sh(["squeue", "-h", "-j", job, "-r", "-o", "%i %T"])
    return dict(l.split() for l in r.stdout.splitlines() if l.strip())


def task_state(job, k):
    r = sh(["scontrol", "show", "job", f"{job}_{k}"])
    m = re.search(r"JobState=(\S+)", r.stdout)
    return m.group(1) if m else "UNKNOWN"


def wait_for(pred, timeout, what):
    end = time.time() + timeout
    while time.time() < end:
        v = pred()
        if v:
            return v
        time.sleep(0.05)
    check(False, f"waited {timeout} s for {what}")
    return None


def haptic_pid(job, k):
    """The haptic process of array task k (its environment names the array job and task)."""
    for p in os.listdir("/proc"):
        if not p.isdigit():
            continue
        try:
            env = open(f"/proc/{p}/environ", "rb").read().split(b"\0")
            exe = os.readlink(f"/proc/{p}/exe")
        except OSError:
            continue
        if os.path.basename(exe) == "haptic" and f"SLURM_ARRAY_JOB_ID={job}".encode() in env and \
                f"SLURM_ARRAY_TASK_ID={k}".encode() in env:
            return int(p)
    return None


def mid_video(res, name):
    """The video's lock is taken (its process is on it) and it is not committed yet."""
    return os.path.exists(os.path.join(res, ".partial", name, ".lock")) and not os.path.exists(os.path.join(res, name))


def kill_mid_video(res, name, what, kill):
    """Waits until `name` is being computed, lets it run a moment (into its decoding: on the
    cpu backend its 24 frames take seconds; a GPU may be done sooner, which the check says), then
    kills."""
    if not wait_for(lambda: mid_video(res, name), 120, f"{what} to start on {name}"):
        return False
    time.sleep(0.3)
    check(mid_video(res, name), f"{name} still in flight when killed")
    kill()
    return True


def inside(tmp):
    """Runs inside tools/slurm_cluster.sh: sbatch, squeue, scancel and scontrol reach the cluster."""
    data = os.path.join(tmp, "data")
    res = os.path.join(data, "results")
    weights = os.path.join(data, "demo1", "inputs", "demo_weights.safetensors")
    script, merge = doc_blocks()
    submit = os.path.join(tmp, "submit")
    os.makedirs(os.path.join(submit, "logs"))  # the script's --output=logs/... is relative to here
    with open(os.path.join(submit, "haptic.sbatch"), "w") as f:
        f.write(script)
    check("#SBATCH --requeue" in script and "haptic batch" in script, "the script read out of docs/batch.md")
    bindir = os.path.join(tmp, "bin")
    os.makedirs(bindir)
    os.symlink(HAPTIC, os.path.join(bindir, "haptic"))
    env = dict(os.environ, PATH=bindir + ":" + os.environ["PATH"])
    # sbatch's own options override the script's #SBATCH lines: 3 shards of 1 CPU on this
    # 2-CPU partition (the script asks for 16 of 8); --export gives the folders.
    t0 = time.time()
    r = sh(["sbatch", "--parsable", f"--array=0-{SHARDS - 1}", "--cpus-per-task=1",
            f"--export=ALL,DATA={data},WEIGHTS={weights}", "haptic.sbatch"], cwd=submit, env=env)
    check(r.returncode == 0, f"sbatch accepts the script (rc {r.returncode}: {r.stderr.strip()})")
    if r.returncode != 0:
        return 1
    job = r.stdout.strip().split(";")[0]
    print(f"array job {job}: {SHARDS} tasks", flush=True)

    # Task 0: stopped mid-video the way the issue says, with scancel --signal=KILL (Slurm sends
    # SIGTERM, then SIGKILL after KillWait). Task 1: its haptic SIGKILLed outright.
    killed = {}

    def scancel():
        r = sh(["scancel", "--signal=KILL", f"{job}_0"])
        check(r.returncode == 0, f"scancel --signal=KILL {job}_0 (rc {r.returncode} {r.stderr.strip()})")
        killed[0] = "scancel --signal=KILL"

    def sigkill():
        pid = haptic_pid(job, 1)
        check(pid is not None, "task 1's haptic process found")
        if pid:
            os.kill(pid, signal.SIGKILL)
            killed[1] = "SIGKILL"

    kill_mid_video(res, "long0", "task 0", scancel)
    kill_mid_video(res, "long1", "task 1", sigkill)
    for k in killed:
        st = wait_for(lambda: task_state(job, k) not in ("RUNNING", "COMPLETING") and task_state(job, k), 60,
                      f"task {k} to stop")
        check(st in ("CANCELLED", "FAILED"), f"task {k} stopped ({killed[k]}): {st}")
    check(not os.path.isdir(os.path.join(res, "long0")) and not os.path.isdir(os.path.join(res, "long1")),
          "both were stopped before their video was committed")
    for k in killed:
        r = sh(["scontrol", "requeue", f"{job}_{k}"])
        check(r.returncode == 0, f"scontrol requeue {job}_{k} (rc {r.returncode} {r.stderr.strip()})")
        # A requeued task waits for a begin time (about 2 minutes); it may start at once.
        sh(["scontrol", "update", f"jobid={job}_{k}", "StartTime=now"])
    wait_for(lambda: not squeue_ids(job), 600, "the array to finish")
    print(f"array finished in {time.time() - t0:.1f} s", flush=True)
    for k in range(SHARDS):
        check(task_state(job, k) == "COMPLETED", f"task {k} completed ({task_state(job, k)})")
        logs = [f for f in os.listdir(os.path.join(submit, "logs")) if f.endswith(f"_{k}.log")]
        check(len(logs) == 1, f"task {k}'s log logs/haptic_{job}_{k}.log ({logs})")
    r = sh(["scontrol", "show", "job", f"{job}_0"])
    check("Restarts=1" in r.stdout, "task 0 ran twice (Restarts=1)")

    # The merge line of the page, as written, with the same DATA.
    r = sh(["bash", "-c", "set -euo pipefail\n" + merge], env=dict(env, DATA=data))
    check(r.returncode == 0, f"the page's merge line (rc {r.returncode}: {r.stderr.strip()[-300:]})")
    s = json.load(open(os.path.join(res, "summary.json")))
    f = json.load(open(os.path.join(res, "failures.json")))
    listed = sorted(e["name"] for e in s["list"])
    names = [l.split()[-1] for l in open(os.path.join(data, "videos.txt")) if l.strip()]
    check(listed == sorted(names), f"the merged report lists every video once: {listed}")
    check(f == [] and s["videos"]["failed"] == 0, f"no failure reported: {f}")
    check(s["shards"]["missing"] == [] and s["incomplete"] == [], f"every shard reported, none incomplete: {s['shards']}")
    for k in range(SHARDS):
        sk = json.load(open(os.path.join(res, f"summary.shard-{k}-of-{SHARDS}.json")))
        mine = sorted(e["name"] for e in sk["list"])
        check(mine == sorted(names[k::SHARDS]), f"shard {k}'s report: its videos once ({mine})")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
