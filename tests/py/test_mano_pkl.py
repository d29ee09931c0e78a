"""The MANO pickle reader (no Python at run time): a MANO-structured Python 2 pickle of the
synthetic hand loads and gives the same LBS as its safetensors; broken pickles are refused
with clear errors."""
import os
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import make_mano_pkl as mk  # noqa: E402
import mano_common as mc  # noqa: E402


def main():
    hb, tool = mc.programs()
    failures = 0
    with tempfile.TemporaryDirectory() as d:
        st_path, m = mc.synthetic_model(tool, d, seed=6)
        inp = mc.random_inputs(np.random.default_rng(9), 5)
        ref = mc.run_mano(hb, st_path, inp, d, "st")

        good = os.path.join(d, "MANO_RIGHT.pkl")
        mk.write(good, mk.mano_dict(m))
        raw = open(good, "rb").read()
        assert raw[:2] == b"\x80\x02" and b"chumpy.reordering" in raw and b"scipy.sparse.csc" in raw
        assert b"_codecs" not in raw, "not a Python 2 style pickle"
        got = mc.run_mano(hb, good, inp, d, "pkl")
        for k in ("vertices", "joints"):
            err = np.abs(got[k] - ref[k]).max()
            ok = got[k].shape == ref[k].shape and err <= 1e-6
            print("pkl vs safetensors %-8s max err %.3e %s" % (k, err, "ok" if ok else "FAIL"))
            failures += not ok

        def refused(name, data, expect):
            path = os.path.join(d, name + ".pkl")
            with open(path, "wb") as f:
                f.write(data)
            try:
                mc.run_mano(hb, path, inp, d, name)
            except RuntimeError as e:
                msg = str(e)
                ok = expect in msg and path in msg
                print("%-12s refused: %s -> %s" % (name, msg.strip().splitlines()[-1], "ok" if ok else "FAIL (wanted '%s')" % expect))
                return not ok
            print("%-12s was accepted -> FAIL" % name)
            return True

        failures += refused("truncated", raw[: len(raw) // 2], "past the end")
        evil = mk.mano_dict(m)
        evil["bs_style"] = mk.Evil()
        failures += refused("unknown_global", mk.dumps(evil), "refused global")  # os.system pickles as posix.system
        bad = mk.mano_dict(m)
        bad["posedirs"] = bad["posedirs"][:, :, :134]
        failures += refused("wrong_shape", mk.dumps(bad), "posedirs")
        bad = mk.mano_dict(m)
        w = bad["weights"].x.copy()
        w[100] *= 1.1
        bad["weights"] = mk.ch(w)
        failures += refused("weights_sum", mk.dumps(bad), "lbs_weights row 100 sums to")
        bad = mk.mano_dict(m)
        bad["J_regressor"] = mk.csc(np.asarray(m["J_regressor"]) * 0.9)
        failures += refused("regressor_sum", mk.dumps(bad), "J_regressor row 0 sums to")
        bad = mk.mano_dict(m)
        del bad["kintree_table"]
        failures += refused("no_kintree", mk.dumps(bad), "kintree_table")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
