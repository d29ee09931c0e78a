"""How the batch tests compare output folders: the byte-stable files (summary.json holds timings
and is left out) and their contents, an npz by its members (the zip stamps its write time)."""
import os
import zipfile

COMPARED = (".npz", ".json", ".glb")


def content(p):
    """The bytes of a file; for an npz, of each member."""
    if p.endswith(".npz"):
        with zipfile.ZipFile(p) as z:
            return [(n, z.read(n)) for n in sorted(z.namelist())]
    with open(p, "rb") as f:
        return f.read()


def compared_files(d, top_only=False):
    """The compared files under folder d (relative paths), or only those directly in it."""
    out = []
    for root, dirs, files in os.walk(d):
        if top_only:
            dirs.clear()
        for f in files:
            rel = os.path.relpath(os.path.join(root, f), d)
            if rel.endswith(COMPARED) and rel != "summary.json":
                out.append(rel)
    return sorted(out)


def differing(a, b, files):
    """Those of `files` present in both folders whose contents differ."""
    return [f for f in files if content(os.path.join(a, f)) != content(os.path.join(b, f))]
