#!/usr/bin/env python3
"""compare_runs.py A B TOL: the observables.csv and checkpoint.h5 of two run
directories agree to TOL relative (tests/mpi/cross_p.sh: the distributed
engine against the serial one, which differ in the order of a few sums).

Relative to what: a component that is zero by symmetry (the x velocity of
a sphere settling along y) is pure round-off, so each value is compared
with the largest magnitude of its quantity over both runs -- a vector's
three components together (vp_x, vp_y, vp_z), every column and step, or
the whole array of a checkpoint item.  max_divergence (itself a round-off
bound) is compared with the velocity scale (dx = 1 in these specs), and
total_charge (zero to round-off) with total_ion_charge.  The padding of a
real field's z rows (the last two of nzp = 2 (nz/2 + 1), which hold no
node) is not compared: FFTW leaves different values there."""
import csv
import re
import sys

import h5py
import numpy as np


def table(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(x) for x in r] for r in rows[1:]])


def main():
    a, b, tol = sys.argv[1], sys.argv[2], float(sys.argv[3])
    ha, ta = table(a + "/observables.csv")
    hb, tb = table(b + "/observables.csv")
    if ha != hb or ta.shape != tb.shape:
        print(f"FAIL: {a} and {b}: different observables or rows")
        return 1
    group = [re.sub(r"_[xyz](_\d+)?$", r"\1", h) for h in ha]
    vel = [k for k, h in enumerate(ha) if h.startswith(("vp_", "mean_velocity_"))]
    worst, bad = 0.0, 0
    for k, h in enumerate(ha):
        cols = [j for j, g in enumerate(group) if g == group[k]]
        if h == "max_divergence":
            cols = vel
        if h == "total_charge" and "total_ion_charge" in ha:
            cols = [ha.index("total_ion_charge")]
        scale = max(np.abs(ta[:, cols]).max(), np.abs(tb[:, cols]).max(), 1e-300)
        err = np.abs(ta[:, k] - tb[:, k]).max() / scale
        worst = max(worst, err)
        if err > tol:
            print(f"FAIL: observable {h}: {err:.3g} relative > {tol:g}")
            bad = 1
    with h5py.File(a + "/checkpoint.h5", "r") as fa, h5py.File(b + "/checkpoint.h5", "r") as fb:
        names = []
        fa.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        for n in names:
            xa, xb = np.asarray(fa[n], dtype=float), np.asarray(fb[n], dtype=float)
            if xa.shape != xb.shape:
                print(f"FAIL: checkpoint {n}: shapes {xa.shape} and {xb.shape}")
                bad = 1
                continue
            if n.startswith("meta/rng"):
                continue
            if xa.ndim == 3:  # a real field [nx][ny][nzp]: nodes only
                xa, xb = xa[..., :-2], xb[..., :-2]
            scale = max(np.abs(xa).max(initial=0), np.abs(xb).max(initial=0), 1e-300)
            err = np.abs(xa - xb).max(initial=0) / scale
            worst = max(worst, err)
            if err > tol:
                print(f"FAIL: checkpoint {n}: {err:.3g} relative > {tol:g}")
                bad = 1
    print(f"{a} vs {b}: largest difference {worst:.3g} relative (tolerance {tol:g})")
    return bad


if __name__ == "__main__":
    sys.exit(main())
