"""Faults of issue 8, end to end through the haptic program:
  1. no Vulkan driver (the loader pointed at no ICD): `--backend vulkan` is one clear error naming
     --backend cpu, exit 1; the default `--backend auto` falls back to the CPU path and says so;
  2. a video that ends early or has an undecodable frame: it is read up to the first frame that
     does not decode, and a video that stops before the frames its container declares is refused
     naming the video and the frame (issue 15: not blamed on the boxes); a file that does not
     open, or an image of a folder that does not decode, is an InputError naming it; always
     exit 1 and no outputs;
  3. SIGTERM / SIGINT during `haptic demo`: exit 128 + signal, no temporary left behind and every
     file present complete (npz loads, json parses, mp4 decodes, glb length matches). The signal
     is sent only once the process has its handlers (SigCgt in /proc/PID/status), then after a
     fraction of a full run: on a loaded machine the start-up alone can take over 0.5 s, and a
     signal before the handlers exist kills the process the default way (issue 15)."""
import glob
import json
import os
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
import zipfile

import cv2
import numpy as np

BIN = os.environ.get("HAPTIC_BIN")
if not BIN or not os.path.exists(BIN):
    print("SKIP: HAPTIC_BIN is not set (the haptic program is not built)")
    sys.exit(77)

work = tempfile.mkdtemp(prefix="haptic_faults_")
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def haptic(*args, env=None, timeout=900):
    return subprocess.run([BIN, *args], capture_output=True, text=True, env=env, timeout=timeout)


def errors(stderr):
    # Only haptic's own errors: decoders print their own noise (libpng error: ...) first.
    return [ln for ln in stderr.splitlines() if ln.startswith("haptic: error:")]


# --- 0. demo inputs (video, boxes, weights) on the CPU path, timed for the signal tests
demo = os.path.join(work, "demo")
t0 = time.time()
p = haptic("demo", "--frames", "12", "--backend", "cpu", "-q", "--out", demo)
demo_seconds = time.time() - t0
if p.returncode != 0:
    print("haptic demo failed:\n" + p.stderr)
    sys.exit(1)
inputs = os.path.join(demo, "inputs")
video = glob.glob(os.path.join(inputs, "*.mp4"))[0]
boxes = [f for f in glob.glob(os.path.join(inputs, "*")) if f.endswith((".json", ".csv"))][0]
weights = glob.glob(os.path.join(inputs, "*.safetensors"))[0]
print(f"demo: {demo_seconds:.1f} s; video {video}")

# --- 1. no Vulkan driver
nodrv = dict(os.environ, VK_ICD_FILENAMES="/nonexistent/icd.json", VK_DRIVER_FILES="/nonexistent/icd.json")
for args in (["run", "--video", video, "--boxes", boxes, "--weights", weights, "--out", os.path.join(work, "nodrv"),
              "--backend", "vulkan", "-q"],
             ["demo", "--frames", "4", "--no-videos", "--out", os.path.join(work, "nodrv_demo"), "-q",
              "--backend", "vulkan"],
             ["devices"]):
    p = haptic(*args, env=nodrv)
    errs = errors(p.stderr)
    check(p.returncode == 1 and len(errs) == 1 and "--backend cpu" in errs[0] and "Traceback" not in p.stderr,
          f"no driver: haptic {args[0]} exits 1 with one error naming --backend cpu "
          f"(rc {p.returncode}: {errs[:2]})")
check(not os.path.exists(os.path.join(work, "nodrv")) or not glob.glob(os.path.join(work, "nodrv", "*.npz")),
      "no driver: no outputs written")
p = haptic("demo", "--frames", "4", "--no-videos", "--out", os.path.join(work, "nodrv_auto"), env=nodrv)
check(p.returncode == 0 and "haptic: backend cpu (auto: no usable Vulkan" in p.stderr,
      f"no driver: the default --backend auto runs on the CPU path and says why (rc {p.returncode}: "
      f"{[l for l in p.stderr.splitlines() if 'backend' in l][:1]} {errors(p.stderr)[:1]})")
p = haptic("run", "--video", video, "--boxes", boxes, "--weights", weights, "--out", os.path.join(work, "nodrv_cpu"),
           "--backend", "cpu", "--no-videos", "-q", env=nodrv)
check(p.returncode == 0, f"no driver: the same run with --backend cpu succeeds (rc {p.returncode} {errors(p.stderr)[:1]})")


# --- 2. broken videos
def run_on(video_path, name):
    out = os.path.join(work, "broken_" + name)
    p = haptic("run", "--video", video_path, "--boxes", boxes, "--weights", weights, "--out", out,
               "--backend", "cpu", "--no-videos", "-q")
    written = glob.glob(os.path.join(out, "*")) if os.path.isdir(out) else []
    return p, written


frames = []
cap = cv2.VideoCapture(video)
while True:
    ok, f = cap.read()
    if not ok:
        break
    frames.append(f)
n = len(frames)
check(n == 12, f"the demo video decodes to its 12 frames ({n})")

# An AVI of the same frames cut after half of its bytes: it opens, but holds fewer frames.
avi = os.path.join(work, "video.avi")
wr = cv2.VideoWriter(avi, cv2.VideoWriter_fourcc(*"MJPG"), 12, (frames[0].shape[1], frames[0].shape[0]))
for f in frames:
    wr.write(f)
wr.release()
data = open(avi, "rb").read()
cut_avi = os.path.join(work, "cut.avi")
open(cut_avi, "wb").write(data[:len(data) // 2])
cut_mp4 = os.path.join(work, "cut.mp4")
open(cut_mp4, "wb").write(open(video, "rb").read()[: os.path.getsize(video) * 2 // 3])
# Garbage over the middle of every JPEG frame of the AVI after the first.
bad_avi = os.path.join(work, "garbled.avi")
b = bytearray(data)
starts = [i for i in range(len(b) - 1) if b[i] == 0xFF and b[i + 1] == 0xD8]
for s in starts[1:]:
    for k in range(s + 200, min(s + 2000, len(b))):
        b[k] = (k * 37) & 0xFF
open(bad_avi, "wb").write(bytes(b))
# A folder of the frames as PNGs with one of them corrupt.
folder = os.path.join(work, "frames")
os.makedirs(folder)
for i, f in enumerate(frames):
    cv2.imwrite(os.path.join(folder, f"{i:04d}.png"), f)
with open(os.path.join(folder, "0005.png"), "r+b") as fh:
    fh.seek(60)
    fh.write(b"\0" * 200)
    fh.truncate(400)

p, written = run_on(avi, "intact_avi")
check(p.returncode == 0, f"the intact AVI runs (rc {p.returncode} {errors(p.stderr)[:1]})")
# The documented behaviour: a video is read up to its first frame that does not decode, and
# one shorter than its boxes is refused by the boxes check; a file that does not open, or an
# image of a folder that does not decode, is refused naming it.
stopped = ["decoding stopped at frame", "frames its container declares", "demo_boxes.json"]
for path, name, mention in ((cut_avi, "cut_avi", stopped + ["cut.avi"]), (cut_mp4, "cut_mp4", ["cut.mp4", "cannot open"]),
                            (bad_avi, "garbled_avi", stopped + ["garbled.avi"]),
                            (folder, "corrupt_png", ["0005.png", "frame 5"])):
    p, written = run_on(path, name)
    errs = errors(p.stderr)
    first = errs[0] if errs else p.stderr.strip()[:200]
    check(p.returncode == 1 and errs and all(m in first for m in mention) and not written,
          f"{name}: refused with exit 1, no outputs, the error names {mention} (rc {p.returncode}: {first})")


# --- 3. signals during haptic demo
def complete(path):
    """Why the file is incomplete, or None."""
    try:
        if path.endswith(".npz"):
            with np.load(path) as z:
                for k in z.files:
                    z[k]
        elif path.endswith(".json"):
            json.load(open(path))
        elif path.endswith(".mp4"):
            c = cv2.VideoCapture(path)
            ok, _ = c.read()
            if not ok:
                return "mp4 does not decode"
        elif path.endswith(".glb"):
            head = open(path, "rb").read(12)
            magic, _, length = struct.unpack("<4sII", head)
            if magic != b"glTF" or length != os.path.getsize(path):
                return f"glb header says {length} bytes, file has {os.path.getsize(path)}"
        elif path.endswith(".safetensors"):
            raw = open(path, "rb").read()
            n, = struct.unpack("<Q", raw[:8])
            header = json.loads(raw[8:8 + n])
            end = max([v["data_offsets"][1] for k, v in header.items() if k != "__metadata__"] + [0])
            if 8 + n + end != len(raw):
                return "safetensors data section does not match the file"
    except Exception as e:  # noqa: BLE001 - any failure to read is the finding
        return f"{type(e).__name__}: {e}"
    return None


def wait_for_handlers(proc, sig, limit=60.0):
    """Seconds until `proc` catches `sig` (its SigCgt mask has the bit), or until it ended."""
    t0 = time.time()
    while time.time() - t0 < limit and proc.poll() is None:
        try:
            with open(f"/proc/{proc.pid}/status") as f:
                caught = next(int(ln.split()[1], 16) for ln in f if ln.startswith("SigCgt:"))
            if caught & (1 << (int(sig) - 1)):
                break
        except (OSError, StopIteration, ValueError):
            pass
        time.sleep(0.005)
    return time.time() - t0


full = os.path.join(work, "full")
t0 = time.time()
p = haptic("demo", "--frames", "24", "--backend", "cpu", "-q", "--out", full)
full_seconds = time.time() - t0
check(p.returncode == 0, f"uninterrupted demo of 24 frames with videos ({full_seconds:.1f} s)")
for frac, sig in ((0.15, signal.SIGTERM), (0.4, signal.SIGINT), (0.65, signal.SIGTERM), (0.85, signal.SIGTERM),
                  (0.95, signal.SIGTERM)):
    out = os.path.join(work, f"sig_{int(frac * 100)}")
    proc = subprocess.Popen([BIN, "demo", "--frames", "24", "--backend", "cpu", "-q", "--out", out],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    waited = wait_for_handlers(proc, sig)
    time.sleep(frac * full_seconds)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    files = [f for f in glob.glob(os.path.join(out, "**", "*"), recursive=True) + glob.glob(os.path.join(out, "**", ".*"), recursive=True)
             if os.path.isfile(f)]
    temps = [f for f in files if ".tmp." in os.path.basename(f)]
    broken = [(f, complete(f)) for f in files if ".tmp." not in f]
    broken = [(os.path.relpath(f, out), why) for f, why in broken if why]
    finished = proc.returncode == 0
    check((proc.returncode == 128 + sig or finished) and not temps and not broken,
          f"{signal.Signals(sig).name} at {waited:.2f} + {frac * full_seconds:.1f} s: rc {proc.returncode}"
          f"{' (had finished)' if finished else ''}, {len(files)} files complete, temporaries {temps}, broken {broken}")

shutil.rmtree(work, ignore_errors=True)
if failures:
    print(f"FAILED ({len(failures)}):\n  " + "\n  ".join(failures))
    sys.exit(1)
print("all faults handled")
