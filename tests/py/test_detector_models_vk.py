"""The four MediaPipe Hands models on the Vulkan backend (tools/detector_graph_run --backend
vulkan: model/detector/graph_vk.h on the device HAPTIC_VK_DEVICE picks, lavapipe here) against
the independent runner, with the same images, metric and 1e-4 bound as test_detector_models.py
(see its docstring for why). The tool fails on any Vulkan validation message.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import test_detector_models  # noqa: E402

if __name__ == "__main__":
    sys.argv = [sys.argv[0], "--backend", "vulkan"]
    sys.exit(test_detector_models.main())
