#!/bin/sh
# SIGTERM to one rank of a distributed run (issue 10: Slurm signals the ranks
# milliseconds apart, or a user signals one): every rank must checkpoint at
# the same step and exit with 143, and nothing may hang (ctest's timeout).
#   signal.sh SPFLOW MPIEXEC "MPIFLAGS" SPEC WORK RANKS WHICH
# WHICH: the index (0-based, in start order) of the rank process signalled.
set -eu
spflow=$1 mpiexec=$2 mpiflags=$3 spec=$4 work=$5 ranks=$6 which=$7
rm -rf "$work"
mkdir -p "$work"
steps=$(sed -n 's/.*"steps": *\([0-9]*\).*/\1/p' "$spec")
sed -e "s/\"steps\": *$steps/\"steps\": 100000/" -e 's/"checkpoint_every": *[0-9]*/"checkpoint_every": 0/' \
  "$spec" > "$work/long.json"
# shellcheck disable=SC2086
$mpiexec -np "$ranks" $mpiflags "$spflow" run "$work/long.json" --out "$work/run" --threads 1 \
  --progress none --distributed > "$work/stdout.txt" 2>&1 &
mp=$!
# a few steps done
n=0
rows() { if [ -f "$work/run/observables.csv" ]; then wc -l < "$work/run/observables.csv"; else echo 0; fi; }
while [ "$(rows)" -lt 4 ]; do
  n=$((n + 1))
  if [ $n -gt 600 ]; then echo "FAIL: no progress"; kill "$mp"; exit 1; fi
  sleep 0.2
done
pids=$(pgrep -P "$mp" -f "spflow run" | sort -n)
[ "$(echo "$pids" | wc -l)" = "$ranks" ] || { echo "FAIL: expected $ranks rank processes of $mp, got: $pids"; kill "$mp"; exit 1; }
pid=$(echo "$pids" | sed -n "$((which + 1))p")
kill -TERM "$pid"
rc=0
wait "$mp" || rc=$?
cat "$work/stdout.txt"
fail=0
[ "$rc" = 143 ] || { echo "FAIL: exit status $rc, expected 143"; fail=1; }
st=$(sed -n 's/.*stop requested at step \([0-9]*\).*/\1/p' "$work/run/log.txt")
ck=$(sed -n 's/.*checkpoint at step \([0-9]*\).*/\1/p' "$work/run/log.txt" | tail -1)
last=$(tail -1 "$work/run/observables.csv" | cut -d, -f1)
echo "signalled rank process $((which + 1)) of $ranks: stop requested at step $st, checkpoint at step $ck, last row $last"
[ -n "$st" ] && [ "$st" = "$ck" ] && [ "$st" = "$last" ] || { echo "FAIL: the steps differ"; fail=1; }
grep -q '"state": "cancelled"' "$work/run/summary.json" || { echo "FAIL: summary.json is not cancelled"; fail=1; }
/usr/bin/python3 -c "import h5py, sys; s = int(h5py.File(sys.argv[1], 'r')['meta/step'][0]); sys.exit(s != int(sys.argv[2]))" \
  "$work/run/checkpoint.h5" "$st" || { echo "FAIL: checkpoint.h5 is not at step $st"; fail=1; }
exit $fail
