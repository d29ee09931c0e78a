#!/usr/bin/env python3
"""A short "real-photo video": a real photo seen by a smoothly moving camera (pan, zoom, roll),
for tracker tests that need motion the real clip lacks (e.g. two hands: tests/data/hands has a
two-hand photo but its one real video shows one hand). The motion is synthetic; the pixels are
the photo's. Every frame's 2x3 affine map (photo pixel -> frame pixel) is returned/saved, so a
test can carry the photo's known landmarks (tests/data/hands/hands_expected.json) into each
frame and has per-frame ground truth.

    python3 tools/make_photo_video.py tests/data/hands/hands.jpg OUT.mp4 [--frames 60] [--fps 25]
    -> OUT.mp4 (mp4v) and OUT.json {"frames", "fps", "size", "affine": [N][2][3]}

    from make_photo_video import photo_video, apply_affine
    frames, mats = photo_video(rgb, 60)       # RGB uint8 frames, float64 [N,2,3]
    apply_affine(mats[i], points_xy)          # [K,2] photo pixels -> frame i pixels

Motion over the clip, t = i / (N - 1) in [0, 1], one smooth period (frame 0 is the photo):
zoom 1 + 0.12 sin(2 pi t), roll 8 sin(2 pi t) degrees, pan (0.06 W sin(2 pi t),
0.04 H (1 - cos(2 pi t))), all about the image centre; bilinear, border replicated.
Measured on hands.jpg (720x382) at 60 frames: at most 12 px of motion per frame (at the image
corners), at most 0.85 degrees of roll per frame, so frame-to-frame tracking stays possible.
"""
import argparse
import json
import math
import sys
from pathlib import Path

import cv2
import numpy as np


def camera_affine(t, width, height, zoom=0.12, roll_deg=8.0, pan=(0.06, 0.04)):
    """The photo -> frame map at time t in [0, 1]."""
    w = 2.0 * math.pi * t
    s = 1.0 + zoom * math.sin(w)
    a = math.radians(roll_deg * math.sin(w))
    cx, cy = width / 2.0, height / 2.0
    dx, dy = pan[0] * width * math.sin(w), pan[1] * height * (1.0 - math.cos(w))
    c, n = s * math.cos(a), s * math.sin(a)
    # frame = R S (p - centre) + centre + pan
    return np.array([[c, -n, cx + dx - (c * cx - n * cy)],
                     [n, c, cy + dy - (n * cx + c * cy)]])


def apply_affine(m, points):
    p = np.asarray(points, np.float64)
    return p @ np.asarray(m)[:, :2].T + np.asarray(m)[:, 2]


def photo_video(rgb, frames=60, **motion):
    """(list of frames as uint8 arrays shaped like rgb, [N,2,3] affine maps)."""
    if frames < 2:
        raise ValueError(f"frames must be >= 2, got {frames}")
    h, w = rgb.shape[:2]
    mats = np.stack([camera_affine(i / (frames - 1), w, h, **motion) for i in range(frames)])
    out = [cv2.warpAffine(rgb, m, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
           for m in mats]
    return out, mats


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("photo")
    ap.add_argument("out", help="output .mp4 (a .json with the affine maps is written beside it)")
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--fps", type=float, default=25.0)
    a = ap.parse_args(argv)
    bgr = cv2.imread(a.photo, cv2.IMREAD_COLOR)
    if bgr is None:
        sys.exit(f"make_photo_video.py: {a.photo}: cannot read the image")
    frames, mats = photo_video(bgr, a.frames)   # BGR in, BGR out: the map does not care
    h, w = bgr.shape[:2]
    out = Path(a.out)
    tmp = out.with_name("." + out.stem + ".partial" + out.suffix)  # keeps the .mp4 suffix
    vw = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), a.fps, (w, h))
    if not vw.isOpened():
        sys.exit(f"make_photo_video.py: {out}: OpenCV cannot write an mp4v video")
    for f in frames:
        vw.write(f)
    vw.release()
    tmp.replace(out)
    meta = {"photo": Path(a.photo).name, "frames": a.frames, "fps": a.fps, "size": [w, h],
            "motion": "synthetic camera motion over a real photo (tools/make_photo_video.py)",
            "affine": mats.round(9).tolist()}
    out.with_suffix(".json").write_text(json.dumps(meta) + "\n")
    print(f"{out}: {a.frames} frames {w}x{h} at {a.fps} fps; affine maps in {out.with_suffix('.json')}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
