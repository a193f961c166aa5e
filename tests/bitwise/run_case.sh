#!/bin/sh
# Bitwise net: run one case of tests/data/bitwise/ with one thread, whole
# and split (stop at step SPLIT, a multiple of output.every, and resume to
# the end), and compare
# observables.csv (%.17g) and the digests of checkpoint.h5 and result.h5
# with the stored references, byte for byte.
#   run_case.sh SPFLOW H5DIGEST CASEDIR WORKDIR SPLIT [--update]
# --update rewrites the references from the whole run: only when results
# change on purpose (record the numbers before and after in the commit).
# The references come from x86-64 Debian 12 (FFTW 3.3.10, FFTW_ESTIMATE
# plans, one thread): another FFTW build or CPU family may pick other
# codelets and round differently.
set -eu
spflow=$1 digest=$2 case=$3 work=$4 split=$5 update=${6:-}
rm -rf "$work"
mkdir -p "$work"
steps=$(sed -n 's/.*"steps": *\([0-9]*\).*/\1/p' "$case/spec.json")
run() { "$spflow" run "$@" --threads 1 --fft-planning estimate --progress none > "$work/stdout.txt" 2>&1 || {
  cat "$work/stdout.txt"; echo "FAIL: spflow run $*"; exit 1; }; }
outputs() { # dir -> dir/observables.csv dir/checkpoint.digest dir/result.digest
  "$digest" "$1/checkpoint.h5" > "$1/checkpoint.digest"
  "$digest" "$1/result.h5" > "$1/result.digest"
}
run "$case/spec.json" --out "$work/whole"
outputs "$work/whole"
if [ "$update" = --update ]; then
  for f in observables.csv checkpoint.digest result.digest; do cp "$work/whole/$f" "$case/$f"; done
  echo "updated $case"
fi
sed "s/\"steps\": *$steps/\"steps\": $split/" "$case/spec.json" > "$work/split_spec.json"
run "$work/split_spec.json" --out "$work/split"
run "$case/spec.json" --out "$work/split" --resume "$work/split/checkpoint.h5"
outputs "$work/split"
fail=0
for v in whole split; do
  for f in observables.csv checkpoint.digest result.digest; do
    if ! cmp -s "$case/$f" "$work/$v/$f"; then
      echo "FAIL: $v run: $f differs from the reference $case/$f"
      diff "$case/$f" "$work/$v/$f" | head -8
      fail=1
    fi
  done
done
[ $fail = 0 ] && echo "bit for bit equal to the reference (whole and resumed at step $split of $steps)"
exit $fail
