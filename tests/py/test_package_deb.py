"""`cpack -G DEB` (issue 16): the package builds from the build folder, installs under /usr,
holds the program, and its Depends name the Debian packages of the shared libraries it links
(dpkg-shlibdeps), checked against the libraries `ldd` finds for the packaged program."""
import os
import re
import shutil
import subprocess
import sys
import tempfile
from checks import check, exit_status


def run(args, **kw):
    return subprocess.run(args, capture_output=True, text=True, timeout=300, **kw)


def owner_package(path):
    """The Debian package holding a library file (dpkg -S), or None."""
    real = os.path.realpath(path)
    for p in (path, real, real.replace("/usr/lib", "/lib", 1)):
        r = run(["dpkg", "-S", p])
        if r.returncode == 0:
            return r.stdout.split(":")[0].strip()
    return None


def package_depends(pkg):
    r = run(["dpkg-query", "-W", "-f=${Depends}", pkg])
    return r.stdout if r.returncode == 0 else ""


def main():
    build = os.environ.get("HAPTIC_BUILD")
    cpack = os.environ.get("HAPTIC_CPACK", "cpack")
    if not build or not os.path.exists(os.path.join(build, "CPackConfig.cmake")):
        print("FAIL: HAPTIC_BUILD has no CPackConfig.cmake")
        return 1
    for tool in ("dpkg-deb", "dpkg-shlibdeps"):
        if not shutil.which(tool):
            print(f"FAIL: {tool} missing (dpkg-dev, in tools/packages.txt)")
            return 1
    tmp = tempfile.mkdtemp(prefix="haptic_deb_")
    try:
        r = run([cpack, "-G", "DEB", "--config", os.path.join(build, "CPackConfig.cmake"), "-B", tmp])
        check(r.returncode == 0, f"cpack -G DEB exits 0 ({(r.stdout + r.stderr).strip()[-600:]})")
        debs = [f for f in os.listdir(tmp) if f.endswith(".deb")]
        check(len(debs) == 1, f"one .deb made ({debs})")
        if r.returncode != 0 or len(debs) != 1:
            return 1
        deb = os.path.join(tmp, debs[0])
        info = run(["dpkg-deb", "-I", deb]).stdout
        print(info)
        fields = dict(re.findall(r"^ ([A-Za-z-]+): (.*)$", info, re.M))
        check(fields.get("Package") == "haptic-vk", "Package: haptic-vk")
        depends = [d.strip().split()[0] for d in re.split(r"[,|]", fields.get("Depends", "")) if d.strip()]
        check(depends, f"Depends is not empty ({fields.get('Depends')})")
        check("libvulkan1" in depends, "Depends names the Vulkan loader (opened at run time)")
        contents = run(["dpkg-deb", "-c", deb]).stdout
        check("./usr/bin/haptic" in contents, "the package holds /usr/bin/haptic")
        check("./usr/share/doc/haptic-vk/README.md" in contents, "and /usr/share/doc/haptic-vk/README.md")
        # Every library the packaged program links directly (its NEEDED entries; what those
        # load in turn their own packages depend on) is in Depends, the C library's and the
        # compiler's runtime packages included.
        root = os.path.join(tmp, "root")
        run(["dpkg-deb", "-x", deb, root])
        exe = os.path.join(root, "usr", "bin", "haptic")
        needed = re.findall(r"\(NEEDED\)\s+Shared library: \[(\S+)\]", run(["readelf", "-dW", exe]).stdout)
        lddout = run(["ldd", exe]).stdout
        where = dict(re.findall(r"^\s*(\S+) => (/\S+)", lddout, re.M))
        # the dynamic loader is listed by its path alone
        where.update({os.path.basename(p): p for p in re.findall(r"^\s*(/\S+) \(0x", lddout, re.M)})
        libs = [where[n] for n in needed if n in where]
        check(len(libs) == len(needed) and len(libs) > 5,
              f"the program's {len(needed)} linked libraries are found ({len(libs)})")
        missing = set()
        for lib in libs:
            pkg = owner_package(lib)
            if not pkg or pkg.split(":")[0] in depends:
                continue
            # A library behind Debian's alternatives (libopenblas.so.0: the file is
            # libopenblas0-pthread's) is depended on through the package that names them all.
            if any(re.search(r"(^|[ ,|])" + re.escape(pkg.split(":")[0]) + r"([ ,|(]|$)", package_depends(d))
                   for d in depends):
                continue
            missing.add(f"{pkg} ({os.path.basename(lib)})")
        check(not missing, f"every linked library's package is in Depends (missing: {sorted(missing)})")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return exit_status()


if __name__ == "__main__":
    sys.exit(main())
