"""What the detector CLI tests share: the real hand footage of tests/data/hands, the check that
the MediaPipe models are installed (a failure in CI, a skip elsewhere), and a video's first
frames as a folder of images."""
import os

import cv2

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DATA = os.path.join(ROOT, "tests", "data", "hands")


def missing_models_status():
    """None when the full models are installed, else the exit status to leave with (1 in CI,
    77 = skipped elsewhere), after saying why."""
    d = os.environ.get("HAPTIC_MODELS") or os.path.join(os.path.expanduser("~"), ".cache", "haptic-vk", "models")
    if all(os.path.exists(os.path.join(d, f"{m}.tflite")) for m in ("palm_detection_full", "hand_landmark_full")):
        return None
    if os.environ.get("CI"):
        print(f"FAIL: the MediaPipe models are missing in {d} (haptic models fetch)")
        return 1
    print(f"SKIP: the MediaPipe models are missing in {d} (haptic models fetch)")
    return 77


def frames_folder(video, n, folder):
    """The first n frames of `video` as PNGs in `folder` (made)."""
    os.makedirs(folder)
    cap = cv2.VideoCapture(video)
    for i in range(n):
        ok, f = cap.read()
        if not ok:
            raise RuntimeError(f"{video}: only {i} frames")
        cv2.imwrite(os.path.join(folder, f"{i:04d}.png"), f)
