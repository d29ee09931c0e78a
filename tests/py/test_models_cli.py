"""`haptic models path|check|fetch`: the installed program gets its hand-tracker models itself.
- path: --detector-models > HAPTIC_MODELS > $XDG_CACHE_HOME > $HOME/.cache, as the tracker looks;
- check: every file's size and SHA-256; one missing or altered file fails (exit 1) naming it and
  the command that fetches exactly that folder;
- fetch: through npm (the real registry; a missing npm fails under CI and skips elsewhere), all
  four verified, idempotent (a second fetch needs no npm at all), a damaged file fetched again;
- refused without writing anything: no npm on PATH, a package with the wrong SHA-256 (a fake
  npm serves one), a folder that cannot be created.
"""
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile

from checks import check, exit_status

MODELS = ["palm_detection_full.tflite", "palm_detection_lite.tflite",
          "hand_landmark_full.tflite", "hand_landmark_lite.tflite"]


def run(binary, args, env, timeout=600):
    return subprocess.run([binary, "models"] + args, capture_output=True, text=True,
                          timeout=timeout, env=env)


def clean_env(home, **extra):
    env = {k: v for k, v in os.environ.items() if k not in ("HAPTIC_MODELS", "XDG_CACHE_HOME")}
    env["HOME"] = home
    env.update(extra)
    return env


def main():
    binary = os.environ.get("HAPTIC_BIN")
    if not binary or not os.path.exists(binary):
        print("SKIP: HAPTIC_BIN not set")
        return 77
    with tempfile.TemporaryDirectory() as tmp:
        home = os.path.join(tmp, "home")
        os.makedirs(home)
        env = clean_env(home)

        # path: each rule in turn
        r = run(binary, ["path"], env)
        check(r.stdout.strip() == os.path.join(home, ".cache/haptic-vk/models"), f"path: HOME's cache ({r.stdout.strip()})")
        r = run(binary, ["path"], clean_env(home, XDG_CACHE_HOME=os.path.join(tmp, "xdg")))
        check(r.stdout.strip() == os.path.join(tmp, "xdg/haptic-vk/models"), f"path: XDG_CACHE_HOME ({r.stdout.strip()})")
        r = run(binary, ["path"], clean_env(home, HAPTIC_MODELS=os.path.join(tmp, "hm")))
        check(r.stdout.strip() == os.path.join(tmp, "hm"), f"path: HAPTIC_MODELS ({r.stdout.strip()})")
        d = os.path.join(tmp, "models")
        r = run(binary, ["path", "--detector-models", d], clean_env(home, HAPTIC_MODELS=os.path.join(tmp, "hm")))
        check(r.stdout.strip() == d, f"path: --detector-models wins ({r.stdout.strip()})")

        # check on an empty folder: exit 1, each file BAD, the exact fetch command
        r = run(binary, ["check", "--detector-models", d], env)
        check(r.returncode == 1, f"check without models exits 1 ({r.returncode})")
        check(r.stdout.count("BAD") == 4 and "missing" in r.stdout, "check lists the 4 files as missing")
        check(f"run haptic models fetch --detector-models {d}" in r.stderr,
              f"check names the fetch command for that folder ({r.stderr.strip()})")

        # fetch refused: no npm on PATH
        nonpm = os.path.join(tmp, "nonpm")
        os.makedirs(nonpm)
        os.symlink(shutil.which("tar"), os.path.join(nonpm, "tar"))
        r = run(binary, ["fetch", "--detector-models", d], clean_env(home, PATH=nonpm))
        check(r.returncode == 1 and "npm not found" in r.stderr and "apt-get install npm" in r.stderr,
              f"fetch without npm: one error saying how to get it ({r.stderr.strip()})")
        check(not os.path.exists(d) or not os.listdir(d), "... and writes nothing")

        # fetch refused: the registry serves other bytes (a fake npm writes a wrong tarball)
        fake = os.path.join(tmp, "fakenpm")
        os.makedirs(fake)
        with open(os.path.join(fake, "npm"), "w") as f:
            f.write('#!/bin/sh\n# npm pack --silent --pack-destination DIR SPEC\n'
                    'echo not-the-package > "$4/mediapipe-hands-0.4.1675469240.tgz"\n')
        os.chmod(os.path.join(fake, "npm"), 0o755)
        r = run(binary, ["fetch", "--detector-models", d], clean_env(home, PATH=fake + ":" + os.environ["PATH"]))
        check(r.returncode == 1 and "has SHA-256" in r.stderr and "(not used)" in r.stderr,
              f"a tarball with the wrong hash is refused ({r.stderr.strip()})")
        check(not os.path.exists(d) or not [n for n in os.listdir(d) if not n.startswith(".")],
              "... and no model file is written")

        # fetch refused: a folder that cannot be created (below a regular file)
        blocker = os.path.join(tmp, "file")
        open(blocker, "w").close()
        r = run(binary, ["fetch", "--detector-models", os.path.join(blocker, "m")], env)
        check(r.returncode == 1 and "cannot create the models folder" in r.stderr,
              f"an uncreatable folder is refused ({r.stderr.strip()})")

        # the real fetch
        if not shutil.which("npm"):
            print(("FAIL" if os.environ.get("CI") else "SKIP") + ": npm not installed (tools/packages.txt)")
            return 1 if os.environ.get("CI") else 77
        r = run(binary, ["fetch", "--detector-models", d], env)
        check(r.returncode == 0 and "(4 fetched now)" in r.stdout,
              f"fetch gets the 4 models ({(r.stdout + r.stderr).strip()[-600:]})")
        r = run(binary, ["check", "--detector-models", d], env)
        check(r.returncode == 0 and r.stdout.count("ok ") == 4, f"check passes after it ({r.stdout.strip()})")
        check(sorted(n for n in os.listdir(d)) == sorted(MODELS), f"only the 4 files are left ({os.listdir(d)})")

        # idempotent: nothing to download, so no npm is needed
        r = run(binary, ["fetch", "--detector-models", d], clean_env(home, PATH=nonpm))
        check(r.returncode == 0 and "(0 fetched now)" in r.stdout, f"a second fetch downloads nothing ({r.stdout.strip()})")

        # a damaged file: check names it, fetch takes it again, the others are kept
        target = os.path.join(d, "hand_landmark_lite.tflite")
        good = hashlib.sha256(open(target, "rb").read()).hexdigest()
        with open(target, "r+b") as f:
            f.truncate(1000)
        r = run(binary, ["check", "--detector-models", d], env)
        check(r.returncode == 1 and "hand_landmark_lite.tflite: is 1000 bytes" in r.stdout,
              f"check names the damaged file ({r.stdout.strip()})")
        r = run(binary, ["fetch", "--detector-models", d], env)
        check(r.returncode == 0 and "fetched again" in r.stdout and "(1 fetched now)" in r.stdout,
              f"fetch replaces only the damaged file ({r.stdout.strip()})")
        check(hashlib.sha256(open(target, "rb").read()).hexdigest() == good, "... with the right bytes")
    return exit_status()


if __name__ == "__main__":
    sys.exit(main())
