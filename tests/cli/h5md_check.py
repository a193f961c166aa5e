#!/usr/bin/env python3
"""h5md_check.py FILE: the structural rules of H5MD 1.1 (h5md.org; the
specification's "H5MD metadata", "Time-dependent data", "Particles group"
and "Simulation box" sections) that a file can be checked against, and the
spflow additions to them.  Prints what it checked; exit 1 on the first
violation.  Used by tests/cli/test_cli.sh (trajectory)."""
import sys

import h5py
import numpy as np


def fail(msg):
    print("H5MD violation: " + msg)
    sys.exit(1)


def fixed_string(obj, name, shape=()):
    """An attribute of fixed-length string type (H5MD 1.1) and the shape."""
    if name not in obj.attrs:
        fail(f"{obj.name}@{name} missing")
    a = obj.attrs.get_id(name)
    t = a.get_type()
    if not isinstance(t, h5py.h5t.TypeStringID) or t.is_variable_str():
        fail(f"{obj.name}@{name} is not a fixed-length string")
    if a.shape != shape:
        fail(f"{obj.name}@{name} has shape {a.shape}, want {shape}")
    v = obj.attrs[name]
    dec = lambda b: b.decode() if isinstance(b, bytes) else str(b)
    return [dec(x) for x in v] if shape else dec(v)


def check(path):
    f = h5py.File(path, "r")
    if "h5md" not in f:
        fail("no /h5md group")
    h = f["h5md"]
    v = h.attrs.get("version")
    if v is None or list(v) != [1, 1] or v.dtype.kind not in "iu":
        fail(f"/h5md@version = {v!r}, want integer [1, 1]")
    for g, names in (("author", ["name"]), ("creator", ["name", "version"])):
        if g not in h:
            fail(f"/h5md/{g} missing")
        for n in names:
            if not fixed_string(h[g], n):
                fail(f"/h5md/{g}@{n} is empty")
    nel = 0
    for gname, grp in f.get("particles", {}).items():
        if "box" not in grp:
            fail(f"/particles/{gname}: no box")
        box = grp["box"]
        dim = box.attrs.get("dimension")
        if dim is None or np.ndim(dim) != 0 or np.asarray(dim).dtype.kind not in "iu":
            fail(f"{box.name}@dimension must be an integer scalar")
        D = int(dim)
        bnd = fixed_string(box, "boundary", (D,))
        if any(b not in ("periodic", "none") for b in bnd):
            fail(f"{box.name}@boundary = {bnd}")
        if "edges" in box:
            e = box["edges"]
            if isinstance(e, h5py.Dataset) and e.shape != (D,) and e.shape != (D, D):
                fail(f"{e.name} has shape {e.shape}")
        elif any(b == "periodic" for b in bnd):
            fail(f"{box.name}: a periodic box needs edges")
        N = None
        pos = grp.get("position")
        for ename, el in grp.items():
            if ename == "box":
                continue
            if isinstance(el, h5py.Dataset):  # time-independent: [N]...
                n = el.shape[0] if el.shape else None
            else:  # time-dependent: step, (time), value
                if "step" not in el or "value" not in el:
                    fail(f"{el.name}: a time-dependent element needs step and value")
                st, val = el["step"], el["value"]
                if st.dtype.kind not in "iu":
                    fail(f"{st.name} must be Integer")
                if st.shape and (st.ndim != 1 or val.shape[0] != st.shape[0]):
                    fail(f"{val.name}: {val.shape[0]} frames, {st.name} {st.shape}")
                s = st[()]
                if st.shape and np.any(np.diff(s) <= 0):
                    fail(f"{st.name} not increasing: {s}")
                if "time" in el:
                    tm = el["time"]
                    if tm.dtype.kind != "f" or tm.shape != st.shape:
                        fail(f"{tm.name} must be Float of the shape of step")
                    if tm.shape and np.any(np.diff(tm[()]) < 0):
                        fail(f"{tm.name} decreasing")
                if ename in ("position", "image", "velocity", "force") and (
                        val.ndim != 3 or val.shape[2] != D):
                    fail(f"{val.name} has shape {val.shape}, want [variable][N][{D}]")
                if ename == "image":
                    if pos is None:
                        fail("image without position")
                    for k in ("step", "time"):
                        if k in el and el[k] != pos[k]:  # h5py: same object = hard link
                            fail(f"{el.name}/{k} is not a hard link to position's")
                n = val.shape[1] if val.ndim > 1 else None
                nel += 1
            if n is not None and ename in ("position", "image", "velocity", "force", "mass",
                                           "species", "id", "charge"):
                if N is not None and n != N:
                    fail(f"{el.name}: {n} particles, others {N}")
                N = n
        print(f"/particles/{gname}: box {D}D {bnd}, {N} particles, "
              f"{grp['position/value'].shape[0] if pos is not None else 0} frames")
    print(f"{path}: H5MD 1.1 structure ok ({nel} time-dependent elements)")


if __name__ == "__main__":
    check(sys.argv[1])
