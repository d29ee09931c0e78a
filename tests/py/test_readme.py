"""README as a newcomer meets it:
- its Python example runs as written under Debian's /usr/bin/python3 (no cv2 needed: it runs with
  a module path holding haptic_vk alone) after the demo, and prints one line per track;
- it opens with exactly the two commands (.ci/run runs them in a clean root) and stays short;
- every link into docs/ resolves, and no user-facing text names a tracker issue number.
"""
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from checks import check, exit_status

SOURCE = Path(__file__).resolve().parents[2]


def block(text, lang):
    m = re.search(r"^```" + lang + r"\n(.*?)^```$", text, re.M | re.S)
    return m.group(1) if m else ""


def main():
    binary = os.environ.get("HAPTIC_BIN")
    module = os.environ.get("HAPTIC_PYMODULE")
    if not binary or not module:
        print("FAIL: HAPTIC_BIN or HAPTIC_PYMODULE not set (the program and the module are built with the tests)")
        return 1
    readme = (SOURCE / "README.md").read_text()
    lines = readme.splitlines()
    check(len(lines) <= 70, f"README is short ({len(lines)} lines, at most 70)")
    cmds = [c for c in block(readme, "sh").splitlines() if c.strip() and not c.lstrip().startswith("#")]
    check(len(cmds) == 2 and all(c.startswith("tools/setup.sh && ") for c in cmds),
          f"README opens with the two set-up-and-run commands ({cmds})")

    for doc in [SOURCE / "README.md"] + sorted((SOURCE / "docs").glob("*.md")):
        text = doc.read_text()
        for link in re.findall(r"\]\(([^)#]+)\)", text):
            if "://" in link:
                continue
            check((doc.parent / link).exists(), f"{doc.relative_to(SOURCE)}: link {link} resolves")
        issues = re.findall(r"\bissues? \d+", text, re.I)
        check(not issues, f"{doc.relative_to(SOURCE)} names no issue number ({issues})")

    example = block(readme, "python")
    check("backend=\"auto\"" in example and "cv2" not in example, "the example uses backend=\"auto\" and no cv2")
    with tempfile.TemporaryDirectory() as tmp:
        r = subprocess.run([binary, "demo", "--out", "haptic_demo", "--backend", "cpu"], cwd=tmp,
                           capture_output=True, text=True, timeout=900)
        check(r.returncode == 0, f"haptic demo ({r.stderr.strip()[-300:]})")
        # A folder with the module alone: the example must not lean on anything else installed.
        only = Path(tmp) / "pymodule"
        only.mkdir()
        (only / Path(module).name).symlink_to(module)
        env = dict(os.environ, PYTHONPATH=str(only), PYTHONNOUSERSITE="1")
        r = subprocess.run(["/usr/bin/python3", "-c", example], cwd=tmp, capture_output=True,
                           text=True, timeout=900, env=env)
        check(r.returncode == 0, f"README's Python example runs under /usr/bin/python3 ({r.stderr.strip()[-600:]})")
        printed = [l for l in r.stdout.splitlines() if l.strip()]
        check(len(printed) == 2 and all(re.match(r"^(left|right)\S* (left|right) \(\d+, 21, 3\) \[", l) for l in printed),
              f"... and prints one line per track ({printed})")
    return exit_status()


if __name__ == "__main__":
    sys.exit(main())
