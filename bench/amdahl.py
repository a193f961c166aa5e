#!/usr/bin/env python3
"""Serial fraction of a one-thread profile, and the Amdahl bound it gives.

    perf script -i DATA | bench/amdahl.py [threads]

reads a `perf record --call-graph dwarf` profile of the step alone (bench/run
--profile makes one) and sorts every sample by its stack: parallel when a
frame is an OpenMP region (GCC outlines each one into NAME._omp_fn.N) or
FFTW (its plans run with the simulation's threads), serial otherwise.  It
prints the share of each leaf function per class and the bound on the
speed-up with N threads, 1 / (s + (1 - s) / N), an upper bound since it
assumes perfect scaling of the parallel part.
"""
import collections
import re
import sys


def main():
    nthr = int(sys.argv[1]) if len(sys.argv) > 1 else 2
    samples = []
    stack = []
    for line in sys.stdin:
        line = line.rstrip("\n")
        if not line.strip():
            if stack:
                samples.append(stack)
            stack = []
            continue
        if not line.startswith((" ", "\t")):
            if stack:
                samples.append(stack)
            stack = []
            continue
        m = re.match(r"\s+[0-9a-f]+\s+(.*?)\s+\((.*)\)\s*$", line)
        if m:
            stack.append((m.group(1), m.group(2)))
    if stack:
        samples.append(stack)
    if not samples:
        sys.exit("amdahl.py: no samples with call stacks")
    leaf = {"parallel": collections.Counter(), "serial": collections.Counter()}
    for st in samples:
        par = any("_omp_fn" in s or "libfftw3" in d for s, d in st)
        name = st[0][0].split("+")[0]
        if "libfftw3" in st[0][1]:
            name = "FFTW"
        elif "kernel" in st[0][1] or st[0][1].startswith("[k"):
            name = "kernel"
        # attribute a library leaf (libm, libc) to the first engine frame
        if not name.startswith(("sp_", "FFTW", "kernel")):
            for s, d in st[1:]:
                if s.startswith("sp_"):
                    name = s.split("+")[0] + " (" + name + ")"
                    break
        leaf["parallel" if par else "serial"][name] += 1
    n = len(samples)
    s = sum(leaf["serial"].values()) / n
    for cls in ("serial", "parallel"):
        tot = sum(leaf[cls].values())
        print(f"{cls}: {100.0 * tot / n:.1f} % of {n} samples")
        for name, c in leaf[cls].most_common(12):
            print(f"  {100.0 * c / n:5.1f} %  {name}")
    print(f"serial fraction s = {s:.3f}: speed-up with {nthr} threads at most "
          f"{1.0 / (s + (1.0 - s) / nthr):.2f} (Amdahl)")


if __name__ == "__main__":
    main()
