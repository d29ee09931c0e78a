"""The golden records of tests/py/detector_goldens.py and the data they are built from:
- every file of tests/data/hands matches the SHA-256 and size its README gives, each < 300 KB;
- the palm input of a photo is the letterboxed image (pixels compared against a direct resize
  of the image into the centre band), and crops use BORDER_REPLICATE;
- the chain "independent runner -> palm decode -> ROI -> rotated crop -> landmark model ->
  projection" reproduces MediaPipe's own expected landmarks: on hands.jpg within the
  thresholds of MediaPipe's hands_test.py (20 px full, 25 px lite, per coordinate), and on
  frames of asl_hand.mp4 within upstream's video tolerance (26 px, full model). Those references
  come from the official MediaPipe runtime, not from anything here, so a wrong crop, anchor,
  decode or runner shows up as a miss of 100s of pixels;
- save() writes npz files that hold exactly the returned arrays.
"""
import hashlib
import itertools
import json
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import detector_goldens as dg  # noqa: E402
import tflite_runner  # noqa: E402

failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        failures.append(what)


def check_data_files():
    readme = (dg.DATA / "README.md").read_text()
    rows = re.findall(r"^\| `([^`]+)` \|[^|]*\|[^|]*\| ([0-9 ]+) \| `([0-9a-f]{64})` \|$", readme, re.M)
    check(len(rows) >= 8, f"README lists {len(rows)} files with size and SHA-256")
    listed = {name for name, _, _ in rows}
    present = {p.name for p in dg.DATA.iterdir() if p.name != "README.md"}
    check(listed == present, f"README lists exactly the files present (extra {present - listed}, "
                             f"missing {listed - present})")
    for name, size, sha in rows:
        p = dg.DATA / name
        data = p.read_bytes() if p.is_file() else b""
        check(len(data) == int(size.replace(" ", "")) and hashlib.sha256(data).hexdigest() == sha,
              f"{name}: {len(data)} bytes, SHA-256 as in the README")
        check(len(data) < 300_000, f"{name} < 300 KB")


def check_tensors():
    rgb = dg.load_rgb(dg.DATA / "hands.jpg")          # 720 x 382: letterbox pads top/bottom
    x, pad = dg.palm_input(rgb)
    h, w = rgb.shape[:2]
    band = 192 * h / w                                # image rows occupy [96 - band/2, 96 + band/2)
    check(abs(pad[1] - (1 - h / w) / 2) < 1e-9 and pad[0] == 0, f"letterbox {pad}")
    top = int(np.ceil(96 - band / 2)) + 1
    check(np.all(x[:top - 2] == 0) and np.all(x[-(top - 2):] == 0), "BORDER_ZERO above and below")
    # Inside the band the tensor is a bilinear 1/3.75 resample of the image; an area-filtered
    # resize of the same region differs by interpolation only (measured mean < 0.03 of range).
    import cv2
    ref = cv2.resize(rgb, (192, int(round(band))), interpolation=cv2.INTER_AREA) / 255.0
    inner = x[top:top + ref.shape[0] - 4]
    check(np.abs(inner - ref[1:1 + inner.shape[0]]).mean() < 0.03,
          f"palm tensor is the image in the centre band (mean diff "
          f"{np.abs(inner - ref[1:1 + inner.shape[0]]).mean():.4f})")
    # A ROI reaching past the image: BORDER_REPLICATE repeats the edge pixel.
    crop, _ = dg.image_to_tensor(rgb, (10.0, 10.0, 100.0, 100.0, 0.0), 224, False)
    check(np.allclose(crop[0, 0], rgb[0, 0] / 255.0), "landmark crop replicates the border")


def check_against_mediapipe():
    exp = json.loads((dg.DATA / "hands_expected.json").read_text())
    vexp = json.loads((dg.DATA / "asl_hand_expected.json").read_text())
    want = np.array(exp["landmarks_px"], float)
    for model, key in (("hand_landmark_full", "full"), ("hand_landmark_lite", "lite")):
        g = dg.goldens(model)
        got = [dg.landmarks_to_image(g["Identity"][i], g["roi"][i])[:, :2]
               for i, lab in enumerate(g["labels"]) if lab.startswith("photo:hands.jpg:")]
        check(len(got) == 2, f"{model}: two hands found in hands.jpg")
        if len(got) == 2:
            err = min(max(np.abs(got[a] - want[0]).max(), np.abs(got[b] - want[1]).max())
                      for a, b in itertools.permutations(range(2)))
            thr = exp["threshold_px"][key]
            check(err < thr, f"{model}: hands.jpg landmarks within {thr} px of MediaPipe's "
                             f"expected (worst coordinate {err:.1f} px)")
        check(np.all(g["Identity_1"][:len(g["labels"]) - 4] > 0.5),
              f"{model}: presence > 0.5 on every real crop")
    g = dg.goldens("hand_landmark_full")
    for i, lab in enumerate(g["labels"]):
        if not lab.startswith("video:"):
            continue
        f = int(lab.split("#")[1].split(":")[0])
        p = dg.landmarks_to_image(g["Identity"][i], g["roi"][i])[:, :2]
        err = np.abs(p - np.array(vexp["landmarks_px"][f])[:, :2]).max()
        check(err < 26, f"{lab}: within 26 px of MediaPipe's tracked landmarks ({err:.1f} px)")


def check_save():
    with tempfile.TemporaryDirectory() as d:
        dg.save(d, ["palm_detection_lite"])
        z = np.load(Path(d) / "palm_detection_lite.npz")
        g = dg.goldens("palm_detection_lite")
        same = all(np.array_equal(z[k], g[k]) for k in ("input", "Identity", "Identity_1", "letterbox"))
        meta = json.loads((Path(d) / "palm_detection_lite.json").read_text())
        check(same and meta["labels"] == g["labels"] and z["input"].dtype == np.float32,
              f"save(): npz holds the arrays {sorted(z.files)}, json the {len(meta['labels'])} labels")
        n = len(g["labels"])
        check(z["Identity"].shape == (n, 2016, 18) and z["input"].shape == (n, 192, 192, 3),
              f"palm golden shapes {z['input'].shape} -> {z['Identity'].shape}")


def main():
    check_data_files()
    if dg.cv2 is None:
        tflite_runner.missing("python3-opencv is not installed")
    check_tensors()
    tflite_runner.require()
    check_against_mediapipe()
    check_save()
    print(f"{len(failures)} failed" if failures else "all passed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
