"""`cmake --install` into a temporary prefix (issue 16): the installed program runs `haptic demo`
with nothing of the build or source tree (no HAPTIC_* paths, another working folder), the
installed Python module imports from the prefix's package folder, and a consumer project
finds the C++ API with find_package(haptic_vk), links haptic_vk::haptic and runs."""
import os
import shutil
import subprocess
import sys
import tempfile
from checks import check, exit_status


def cache_vars(build):
    out = {}
    with open(os.path.join(build, "CMakeCache.txt")) as f:
        for line in f:
            if "=" in line and not line.startswith(("#", "//")):
                k, v = line.rstrip("\n").split("=", 1)
                out[k.split(":")[0]] = v
    return out


def clean_env(extra=None):
    # The installed tree must stand alone: none of the test harness's build/source paths.
    e = {k: v for k, v in os.environ.items() if not k.startswith("HAPTIC_")}
    e.update(extra or {})
    return e


def run(args, **kw):
    return subprocess.run(args, capture_output=True, text=True, timeout=300, **kw)


def main():
    build = os.environ.get("HAPTIC_BUILD")
    cmake = os.environ.get("HAPTIC_CMAKE", "cmake")
    source = os.environ.get("HAPTIC_SOURCE")
    if not build or not os.path.exists(os.path.join(build, "CMakeCache.txt")):
        print("FAIL: HAPTIC_BUILD (the build folder) is not set")
        return 1
    cache = cache_vars(build)
    tmp = tempfile.mkdtemp(prefix="haptic_install_")
    try:
        prefix = os.path.join(tmp, "prefix")
        r = run([cmake, "--install", build, "--prefix", prefix])
        check(r.returncode == 0, f"cmake --install --prefix exits 0 ({r.stderr.strip()[-400:]})")
        if r.returncode != 0:
            return 1
        haptic = os.path.join(prefix, "bin", "haptic")
        check(os.access(haptic, os.X_OK), "bin/haptic installed")
        doc = os.path.join(prefix, "share", "doc", "haptic-vk", "README.md")
        check(os.path.exists(doc), "share/doc/haptic-vk/README.md installed")

        # The demo, small: 8 frames (one window), CPU path, no videos.
        work = os.path.join(tmp, "work")
        os.makedirs(work)
        r = run([haptic, "demo", "--out", "demo", "--frames", "8", "--backend", "cpu", "--no-videos",
                 "--quiet"], cwd=work, env=clean_env())
        check(r.returncode == 0, f"installed haptic demo exits 0 ({r.stderr.strip()[-400:]})")
        check(os.path.exists(os.path.join(work, "demo", "summary.json")), "the demo wrote summary.json")

        pydir = cache.get("HAPTIC_INSTALL_PYTHONDIR")
        if pydir:
            site = os.path.join(prefix, pydir)
            python = cache.get("Python3_EXECUTABLE") or cache.get("_Python3_EXECUTABLE") or sys.executable
            r = run([python, "-c", "import haptic_vk; print(haptic_vk.__file__)"], cwd=work,
                    env=clean_env({"PYTHONPATH": site}))
            check(r.returncode == 0, f"import haptic_vk from {pydir} ({r.stderr.strip()[-400:]})")
            check(r.stdout.strip().startswith(site), f"the module imported is the installed one ({r.stdout.strip()})")
        else:
            print("note: the Python module is not built here (python3-dev, pybind11-dev); not checked")

        config = os.path.join(prefix, cache.get("HAPTIC_INSTALL_CMAKEDIR", "lib/cmake/haptic_vk"),
                              "haptic_vkConfig.cmake")
        if os.path.exists(config):
            consumer = os.path.join(source, "tests", "data", "api_consumer")
            cbuild = os.path.join(tmp, "consumer")
            # The consumer is built the way a user would: only the prefix, no compiler cache.
            r = run([cmake, "-S", consumer, "-B", cbuild, "-DCMAKE_BUILD_TYPE=Release",
                     "-DCMAKE_PREFIX_PATH=" + prefix], env=clean_env())
            check(r.returncode == 0, f"consumer configures with find_package(haptic_vk) ({(r.stdout + r.stderr).strip()[-600:]})")
            if r.returncode == 0:
                r = run([cmake, "--build", cbuild], env=clean_env())
                check(r.returncode == 0, f"consumer builds ({(r.stdout + r.stderr).strip()[-600:]})")
                exe = os.path.join(cbuild, "api_consumer")
                if r.returncode == 0:
                    r = run([exe], cwd=work, env=clean_env())
                    check(r.returncode == 0, f"consumer runs ({(r.stdout + r.stderr).strip()[-400:]})")
                    print(r.stdout.strip())
        else:
            check(cache.get("HAPTIC_API_SHARED", "OFF").upper() not in ("ON", "1", "TRUE"),
                  "no CMake package installed only where the API library is not built shared")
            print("note: the C++ API is installed only with -DHAPTIC_API_SHARED=ON; not checked")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return exit_status()


if __name__ == "__main__":
    sys.exit(main())
