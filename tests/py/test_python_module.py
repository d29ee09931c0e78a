"""The Python module haptic_vk (issue 16) against the `haptic` program on the same inputs:
- Model.run on the demo video, given as its path and as frames in memory (a strided view) with
  the boxes as a dict: every track's arrays, keys and dtypes equal to the program's
  <track>.npz bit for bit on the Vulkan backend (both run the same code on the same device, so
  there is no tolerance to derive: any difference is a bug); on the CPU path too, for a
  Fortran-ordered copy of the frames and for boxes found by the hand tracker;
- Model.forward, mano, detect and evaluate (on files and on dicts of arrays) against
  `haptic forward`, `mano`, `detect` and `eval`;
- bad input raises ValueError with the program's message; frames of the wrong dtype or shape
  are refused; a progress callback is called and its exception comes out; the GIL is released
  while the network runs.
Run by ctest with Debian's python3 (numpy, cv2, pytest); the module is imported from the folder
of $HAPTIC_PYMODULE.
"""
import json
import os
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
# The demo's video: one window of the demo model's T = 8 (lavapipe runs a window in ~10 s with
# the validation layer on; the CPU path in ~1 s). More windows run the same code per window.
FRAMES = 8

BIN = os.environ.get("HAPTIC_BIN", "")
# The built module (set by ctest where CMake found python3-dev and pybind11-dev).
MODULE = os.environ.get("HAPTIC_PYMODULE", "")
if MODULE:
    sys.path.insert(0, os.path.dirname(MODULE))


def haptic(*args, check=True):
    r = subprocess.run([BIN] + [str(a) for a in args], capture_output=True, text=True, timeout=600)
    if check:
        assert r.returncode == 0, f"haptic {' '.join(map(str, args[:1]))} failed: {r.stderr[-600:]}"
    return r


def cli_error(r):
    """The message of the program's one error line, without its 'haptic: error: ' prefix."""
    lines = [l for l in r.stderr.splitlines() if l.startswith("haptic: error: ")]
    assert r.returncode == 1 and len(lines) == 1, f"exit {r.returncode}: {r.stderr[-600:]}"
    return lines[0][len("haptic: error: "):]


def assert_same_arrays(ours, npz_path, what):
    z = np.load(npz_path)
    assert sorted(ours) == sorted(z.files), f"{what}: keys {sorted(ours)} vs {sorted(z.files)}"
    for k in z.files:
        a, b = ours[k], z[k]
        assert isinstance(a, np.ndarray), f"{what}: {k} is a {type(a)}"
        assert a.dtype == b.dtype and a.shape == b.shape, f"{what}: {k} {a.dtype}{a.shape} vs {b.dtype}{b.shape}"
        diff = np.nanmax(np.abs(a.astype(float) - b)) if a.dtype.kind == "f" and a.size else "n/a"
        assert a.tobytes() == b.tobytes(), f"{what}: {k} differs (largest difference {diff})"


@pytest.fixture(scope="module")
def hv():
    import haptic_vk
    return haptic_vk


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """The demo's inputs (video, boxes, random-weight model with its hand model, true joints)
    and the program's `haptic run` outputs on them."""
    tmp = tmp_path_factory.mktemp("demo")
    out = tmp / "demo"
    haptic("demo", "--out", out, "--frames", FRAMES, "--backend", "cpu", "--no-videos", "--quiet")
    d = {"tmp": tmp, "inputs": out / "inputs"}
    d["video"] = str(d["inputs"] / "demo_input.mp4")
    d["boxes"] = str(d["inputs"] / "demo_boxes.json")
    d["weights"] = str(d["inputs"] / "demo_weights.safetensors")
    d["truth"] = [str(p) for p in (d["inputs"]).iterdir() if p.is_dir()]
    for backend in ("vulkan", "cpu"):
        d[backend] = tmp / f"cli_run_{backend}"
        haptic("run", "--video", d["video"], "--boxes", d["boxes"], "--weights", d["weights"], "--out", d[backend],
               "--backend", backend, "--no-videos", "--quiet")
    d["tracks"] = sorted(p.stem for p in d["vulkan"].glob("*.npz"))
    assert d["tracks"], "the program's run gave no tracks"
    return d


@pytest.fixture(scope="module")
def model(hv, demo):
    return hv.Model(demo["weights"], backend="vulkan")


@pytest.fixture(scope="module")
def model_cpu(hv, demo):
    return hv.Model(demo["weights"], backend="cpu")


@pytest.fixture(scope="module")
def frames(demo):
    import cv2
    cap = cv2.VideoCapture(demo["video"])
    out = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        out.append(cv2.cvtColor(f, cv2.COLOR_BGR2RGB))
    assert len(out) == FRAMES
    return np.stack(out)


def check_run(result, demo, what, backend="vulkan"):
    assert sorted(result) == demo["tracks"], f"{what}: tracks {sorted(result)} vs {demo['tracks']}"
    for tid in demo["tracks"]:
        assert_same_arrays(result[tid], demo[backend] / f"{tid}.npz", f"{what}: {tid}")


def test_devices(hv):
    ours = hv.devices()
    text = haptic("devices").stdout
    listed = [l for l in text.splitlines() if l.lstrip("* ").startswith("[")]
    assert len(ours) == len(listed), f"{len(ours)} devices vs the program's {len(listed)}"
    for d, line in zip(ours, listed):
        assert f"[{d['index']}] {d['name']} ({d['type']})" in line
        assert d["chosen"] == line.startswith("* ")


def test_run_path_matches_cli(model, demo):
    assert model.backend == "vulkan"
    # On a thread: while the network runs without the GIL, this thread keeps counting.
    ticks, result = 0, {}
    t = threading.Thread(target=lambda: result.update(model.run(demo["video"], boxes=demo["boxes"])))
    t.start()
    while t.is_alive():
        ticks += 1
        time.sleep(0.005)
    t.join()
    assert ticks > 20, f"the main thread ran {ticks} times during the run"
    check_run(result, demo, "video path")


def test_run_strided_frames_and_boxes_dict(model, model_cpu, demo, frames):
    # The same pixels through a negative-stride view (the width flipped twice): copied into C
    # order, never read through the wrong strides.
    flipped = np.ascontiguousarray(frames[:, :, ::-1])[:, :, ::-1]
    assert not flipped.flags.c_contiguous
    boxes = json.load(open(demo["boxes"]))
    calls = []
    check_run(model.run(flipped, boxes=boxes, progress=lambda *a: calls.append(a)), demo, "strided frames")
    assert calls and all(c[0] == "network" for c in calls) and calls[-1][1:] == (FRAMES, FRAMES), calls
    fortran = np.asfortranarray(frames)
    check_run(model_cpu.run(fortran, boxes=boxes), demo, "Fortran-ordered frames on the CPU path", "cpu")


def test_bad_frames_refused(model_cpu, demo, frames):
    for bad, needle in [(frames.astype(np.float32), "uint8"), (frames[..., 0], "(T, H, W, 3)"),
                        (np.concatenate([frames, frames[..., :1]], -1), "(T, H, W, 3)"),
                        (frames[:0], "at least one frame"), ([[1, 2, 3]], "numpy array")]:
        with pytest.raises(ValueError) as e:
            model_cpu.run(bad, boxes=demo["boxes"])
        assert needle in str(e.value), str(e.value)


def test_bad_inputs_have_the_cli_message(hv, model_cpu, demo):
    tmp = demo["tmp"]
    short = json.load(open(demo["boxes"]))
    short["tracks"][0]["boxes"] = short["tracks"][0]["boxes"][:-3]
    short_path = tmp / "short.json"
    short_path.write_text(json.dumps(short))
    cases = [
        {"video": str(tmp / "nope.mp4"), "boxes": demo["boxes"]},
        {"video": demo["video"], "boxes": str(short_path)},
        {"video": demo["video"], "boxes": demo["boxes"], "window": 1},
    ]
    for i, kw in enumerate(cases):
        args = ["run", "--weights", demo["weights"], "--backend", "cpu", "--no-videos", "--quiet",
                "--out", tmp / f"bad{i}", "--video", kw["video"], "--boxes", kw["boxes"]]
        if "window" in kw:
            args += ["--window", kw["window"]]
        want = cli_error(haptic(*args, check=False))
        with pytest.raises(ValueError) as e:
            model_cpu.run(**kw)
        assert str(e.value) == want
    r = haptic("run", "--video", demo["video"], "--boxes", demo["boxes"], "--weights", tmp / "none.safetensors",
               "--out", tmp / "bad_w", "--backend", "cpu", "--quiet", check=False)
    with pytest.raises(ValueError) as e:
        hv.Model(str(tmp / "none.safetensors"), backend="cpu")
    assert str(e.value) == cli_error(r)


def test_progress_exception(model_cpu, demo):
    class Stop(Exception):
        pass

    def stop(stage, done, total):
        raise Stop(stage)

    with pytest.raises(Stop):
        model_cpu.run(demo["video"], boxes=demo["boxes"], progress=stop)


def test_forward_matches_cli(model, demo):
    T = 2  # any T up to the frame table; 2 keeps lavapipe's share short
    rng = np.random.default_rng(3)
    img = rng.standard_normal((1, T, 3, 256, 256)).astype(np.float32)
    orig = rng.standard_normal((1, T, 3, 256, 256)).astype(np.float32)
    inp, out = demo["tmp"] / "fwd_in.npz", demo["tmp"] / "fwd_out.npz"
    np.savez(inp, img=img, orig_img=orig)
    haptic("forward", "--weights", demo["weights"], "--inputs", inp, "--out", out, "--backend", "vulkan")
    assert_same_arrays(model.forward(img, orig), out, "forward")
    with pytest.raises(ValueError) as e:
        model.forward(img[:, :, :2], orig)
    bad = demo["tmp"] / "fwd_bad.npz"
    np.savez(bad, img=img[:, :, :2], orig_img=orig)
    msg = cli_error(haptic("forward", "--weights", demo["weights"], "--inputs", bad, "--out", out, "--backend",
                           "vulkan", check=False))
    # The program names its file where the module names "forward inputs".
    assert str(e.value) == msg.replace(str(bad), "forward inputs")


def test_mano_matches_cli(hv, demo):
    rng = np.random.default_rng(5)
    N = 4
    # Rotations from random axis-angles (Rodrigues), as the network would give.
    aa = rng.normal(0, 0.5, (N, 16, 3))
    th = np.linalg.norm(aa, axis=-1, keepdims=True)[..., None]
    k = aa / np.linalg.norm(aa, axis=-1, keepdims=True)
    K = np.zeros((N, 16, 3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -k[..., 2], k[..., 1], -k[..., 0]
    K = K - np.swapaxes(K, -1, -2)
    R = (np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K).astype(np.float32)
    betas = rng.normal(0, 1, (N, 10)).astype(np.float32)
    inp, out = demo["tmp"] / "mano_in.npz", demo["tmp"] / "mano_out.npz"
    np.savez(inp, global_orient=R[:, :1], hand_pose=R[:, 1:], betas=betas)
    haptic("mano", "--mano", demo["weights"], "--inputs", inp, "--out", out, "--backend", "vulkan")
    assert_same_arrays(hv.mano(demo["weights"], R[:, :1], R[:, 1:], betas, backend="vulkan"), out, "mano")


def test_evaluate_matches_cli(hv, demo):
    truth = demo["truth"]
    assert len(truth) == 1, f"the demo's inputs hold one folder of true joints, found {truth}"
    j = demo["tmp"] / "eval.json"
    haptic("eval", "--pred", demo["vulkan"], "--gt", truth[0], "--clip", 4, "--json", j)
    assert hv.evaluate(str(demo["vulkan"]), truth[0], clip=4) == json.load(open(j))
    # The same as dicts of arrays: per track as Model.run gives them (the npz's arrays and its
    # "side" string), and one track alone.
    pred = {tid: dict(np.load(demo["vulkan"] / f"{tid}.npz")) for tid in demo["tracks"]}
    gt = {tid: dict(np.load(os.path.join(truth[0], f"{tid}.npz"))) for tid in demo["tracks"]}
    assert hv.evaluate(pred, gt, clip=4) == json.load(open(j))
    tid = demo["tracks"][0]
    one = demo["tmp"] / "eval_one.json"
    haptic("eval", "--pred", demo["vulkan"] / f"{tid}.npz", "--gt", os.path.join(truth[0], f"{tid}.npz"),
           "--clip", 4, "--json", one)
    want = json.load(open(one))
    want["tracks"] = {"track": want["tracks"][tid]}  # a lone track has no file name to be called by
    assert hv.evaluate(pred[tid], gt[tid], clip=4) == want
    del gt[tid]
    with pytest.raises(ValueError, match="no ground truth"):
        hv.evaluate(pred, gt, clip=4)
    r = haptic("eval", "--pred", demo["vulkan"], "--gt", truth[0], "--clip", 1, check=False)
    with pytest.raises(ValueError) as e:
        hv.evaluate(str(demo["vulkan"]), truth[0], clip=1)
    assert str(e.value) == cli_error(r)


def asl_frames(tmp_path, n):
    """The first n frames of the real hand video as a folder, and as an RGB array."""
    from hand_data import DATA, frames_folder, missing_models_status
    if missing_models_status() is not None:
        pytest.skip("the MediaPipe models are not installed")
    import cv2
    folder = tmp_path / "frames"
    frames_folder(os.path.join(DATA, "asl_hand.mp4"), n, str(folder))
    rgb = np.stack([cv2.cvtColor(cv2.imread(str(p)), cv2.COLOR_BGR2RGB) for p in sorted(folder.iterdir())])
    return folder, rgb


def test_detect_matches_cli(hv, tmp_path):
    folder, rgb = asl_frames(tmp_path, 3)
    out = tmp_path / "detect"
    # The CPU path: lavapipe runs the detector's graphs ~30x slower, and the module's code is
    # the same on both backends.
    haptic("detect", "--video", folder, "--out", out, "--backend", "cpu", "--no-videos", "--quiet")
    boxes, kp = json.load(open(out / "boxes.json")), json.load(open(out / "keypoints.json"))
    ours = hv.detect(str(folder), backend="cpu")
    assert ours["boxes"] == boxes and ours["keypoints"] == kp and ours["frames"] == 3
    again = hv.detect(rgb, backend="cpu")
    assert again["boxes"] == boxes and again["keypoints"] == kp


def test_run_without_boxes_matches_cli(model_cpu, demo, tmp_path):
    # The hand tracker first, then the network on its boxes, as `haptic run` without --boxes.
    folder, rgb = asl_frames(tmp_path, 3)
    out = tmp_path / "run"
    haptic("run", "--video", folder, "--weights", demo["weights"], "--out", out, "--backend", "cpu",
           "--no-videos", "--quiet")
    tracks = sorted(p.stem for p in out.glob("*.npz"))
    ours = model_cpu.run(rgb)
    assert sorted(ours) == tracks and tracks
    for tid in tracks:
        assert_same_arrays(ours[tid], out / f"{tid}.npz", f"detected: {tid}")


if __name__ == "__main__":
    if not BIN or not os.path.exists(BIN):
        print("SKIP: HAPTIC_BIN (the haptic program) is not set or missing")
        sys.exit(77)
    if not MODULE:
        print("SKIP: the haptic_vk module is not configured (CMake needs python3-dev and pybind11-dev)")
        sys.exit(77)
    if not os.path.exists(MODULE):
        print(f"FAIL: {MODULE} is not built (cmake --build build --target haptic_vk_py)")
        sys.exit(1)
    sys.exit(pytest.main([__file__, "-v", "-p", "no:cacheprovider"]))


def test_precision(hv, demo, model_cpu):
    """precision= is `--precision`: bf16 on the CPU path differs from f32 (it is really bf16) by
    about bf16's rounding (2^-9 of a value; measured ~3e-3 of token_out's range on the random demo
    model, bar 5 %), f16 on the CPU path and f16 with another precision are refused with the
    program's message, and the choice is readable."""
    assert model_cpu.precision == "f32" and "f32" in model_cpu.precision_choice
    bf = hv.Model(demo["weights"], backend="cpu", precision="bf16")
    assert bf.precision == "bf16" and "bf16" in bf.device_name, (bf.precision, bf.device_name)
    rng = np.random.default_rng(5)
    img = rng.standard_normal((1, 2, 3, 256, 256)).astype(np.float32)
    orig = rng.standard_normal((1, 2, 3, 256, 256)).astype(np.float32)
    a, b = model_cpu.forward(img, orig)["token_out"], bf.forward(img, orig)["token_out"]
    rel = float(np.abs(a - b).max() / (a.max() - a.min()))
    assert 1e-4 < rel < 0.05, f"bf16 token_out off f32 by {rel:.2e} of the range"
    with pytest.raises(ValueError, match="the CPU path has no fp16"):
        hv.Model(demo["weights"], backend="cpu", f16=True)
    with pytest.raises(ValueError, match="f16 is precision 'f16'"):
        hv.Model(demo["weights"], backend="cpu", f16=True, precision="bf16")
    with pytest.raises(ValueError, match="expected f32, f16, bf16 or auto"):
        hv.Model(demo["weights"], backend="cpu", precision="fp8")
    auto = hv.Model(demo["weights"], backend="cpu", precision="auto")
    assert auto.precision in ("f32", "bf16") and auto.precision_choice.startswith("auto:"), auto.precision_choice
