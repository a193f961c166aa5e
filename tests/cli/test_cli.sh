#!/usr/bin/env bash
# spflow run from the command line, as the daemon and users drive it:
#   ndjson   --progress ndjson:FD gives one JSON object per line (start,
#            progress, snapshot, checkpoint, done) and the files exist
#   progress_file  --progress ndjson:@FILE appends the same objects to FILE
#            (a second run adds its own after the first's, nothing lost)
#   sigterm  SIGTERM mid-run writes a checkpoint and exits 143; --resume then
#            completes, and its observables equal an uninterrupted run's
#   invalid  an invalid spec exits 2 and names the pointer
#   mode     a mode not built in is refused with a message naming it
#   refuse   an --out holding results is refused (files untouched) unless
#            --resume or --force; a directory with only the job file is fine
#   threads  --threads, else OMP_NUM_THREADS, else SLURM_CPUS_PER_TASK
#   help     every subcommand answers -h and --help (usage, options,
#            environment; exit 0) without contacting a daemon
#   summary  summary.json averages the rows with step > S (output.average_from
#            as default 0.25, a fraction and a step), its standard error is
#            the 10-block one recomputed here, the block length is stated;
#            a non-integer step or one at or past steps is refused
#   nonode   SP_WITH_NODE=0 scripts/deps never runs npm
#   h5       result.h5 field snapshots chunked + shuffle + deflate at
#            output.compression (default 4; 0 = contiguous) with the same
#            numbers, units attributes; particle frames and the VTK particle
#            file carry the orientation quaternion (a torqued sphere turns)
#   trajectory  output.particles_every: H5MD frames at their own interval in
#            result.h5 (structure checked by h5md_check.py), result.xmf listing
#            those at snapshot steps, a resumed run's frames bitwise equal and
#            none twice, 0 = none; msd.csv, vacf.csv, analysis.json written at
#            the end; spflow analyze and its errors
#   udf      spflow import-udf: KAPSEL input UDFs (tests/cli/udf/, written from
#            the seed paper's input definition) become the expected job
#            documents; unmappable options are named; chains and CONTINUE fail
set -euo pipefail
spflow="$1"
what="$2"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# measured FFT plans are cached here, not in the user's home
export XDG_CACHE_HOME="$tmp/cache"
py=/usr/bin/python3
cat > "$tmp/job.json" <<'JSON'
{"mode": "navier_stokes", "mesh": {"n": [16, 16, 16]},
 "fluid": {"fix_cell": [true, true, true]},
 "particles": {"radius": 3, "xi": 2, "species": [{"count": 2, "mass_ratio": 2}]},
 "gravity": {"g": 0.01}, "steps": 400, "seed": 7,
 "output": {"every": 50, "checkpoint_every": 100, "formats": ["hdf5", "vtk"]}}
JSON
case "$what" in
ndjson)
  "$spflow" run "$tmp/job.json" --out "$tmp/a" --threads 1 --progress ndjson:3 3> "$tmp/p.ndjson" 2> "$tmp/err"
  $py - "$tmp/p.ndjson" <<'PY'
import json, sys
lines = open(sys.argv[1]).read().splitlines()
ev = [json.loads(l) for l in lines]
kinds = [e["event"] for e in ev]
assert kinds[0] == "start", kinds[:3]
assert kinds[-1] == "done" and ev[-1]["state"] == "completed", ev[-1]
assert "snapshot" in kinds and "checkpoint" in kinds and "progress" in kinds
p = [e for e in ev if e["event"] == "progress"][-1]
assert p["step"] == 400 and p["steps"] == 400 and abs(p["fraction"] - 1) < 1e-12
assert "kinetic_energy" in p["observables"] and "vp_y" in p["observables"]
print("ndjson ok:", len(ev), "events")
PY
  for f in spec.json observables.csv summary.json log.txt result.h5 result.xmf checkpoint.h5 vtk/fields.pvd vtk/particles.pvd; do
    [ -s "$tmp/a/$f" ] || { echo "missing $f"; exit 1; }
  done
  ;;
summary)
  cat > "$tmp/s.json" <<'JSON'
{"mode": "navier_stokes", "mesh": {"n": [16, 16, 16]},
 "fluid": {"fix_cell": [true, true, true]},
 "particles": {"radius": 3, "xi": 2, "species": [{"count": 2, "mass_ratio": 2}]},
 "gravity": {"g": 0.01}, "steps": 400, "seed": 7,
 "output": {"every": 400, "observables_every": 2}}
JSON
  check() { # $1 = average_from or "", $2 = the expected S
    if [ -n "$1" ]; then
      sed "s/\"observables_every\": 2/\"observables_every\": 2, \"average_from\": $1/" "$tmp/s.json" > "$tmp/s2.json"
    else cp "$tmp/s.json" "$tmp/s2.json"; fi
    rm -rf "$tmp/s"
    "$spflow" run "$tmp/s2.json" --out "$tmp/s" --threads 1 --progress none 2> "$tmp/err" || { cat "$tmp/err"; exit 1; }
    $py - "$tmp/s" "$2" <<'PY'
import csv, json, math, sys
d, S = sys.argv[1], int(sys.argv[2])
rows = list(csv.reader(open(d + "/observables.csv")))
head, body = rows[0], [[float(x) for x in r] for r in rows[1:]]
w = [r for r in body if r[0] > S]
s = json.load(open(d + "/summary.json"))
assert s["average_from_step"] == S, (s["average_from_step"], S)
assert s["average_rows"] == len(w) and len(w) > 0, (s["average_rows"], len(w))
bl = len(w) // 10
assert s["stderr_blocks"] == 10 and s["block_rows"] == bl and s["block_steps"] == 2 * bl, s
for name in ("kinetic_energy", "vp_y"):
    i = head.index(name)
    x = [r[i] for r in w]
    mean = sum(x) / len(x)
    bm = [sum(x[b * bl:(b + 1) * bl]) / bl for b in range(10)]
    m = sum(bm) / 10
    se = math.sqrt(sum((v - m) ** 2 for v in bm) / 90)
    got = s["averages"][name]
    assert abs(got["mean"] - mean) <= 1e-12 * abs(mean), (name, got, mean)
    assert abs(got["stderr"] - se) <= 1e-5 * se, (name, got, se)
print("summary window S =", S, "rows", len(w), "block", bl, "rows")
PY
  }
  check "" 100
  check 0.5 200
  check 300 300
  check 0 0
  for bad in 2.5 400; do
    sed "s/\"observables_every\": 2/\"observables_every\": 2, \"average_from\": $bad/" "$tmp/s.json" > "$tmp/bad.json"
    set +e
    "$spflow" validate "$tmp/bad.json" > "$tmp/out" 2>&1
    rc=$?
    set -e
    [ $rc -eq 2 ] || { echo "average_from $bad: exit $rc"; cat "$tmp/out"; exit 1; }
    grep -q "/output/average_from" "$tmp/out" || { echo "average_from $bad: pointer not named"; cat "$tmp/out"; exit 1; }
    echo "average_from $bad refused: $(grep average_from "$tmp/out" | head -1)"
  done
  ;;
progress_file)
  sed 's/"steps": 400/"steps": 60/' "$tmp/job.json" > "$tmp/short.json"
  for i in 1 2; do
    "$spflow" run "$tmp/short.json" --out "$tmp/a" --force --threads 1 \
      --progress "ndjson:@$tmp/progress.ndjson" 2> "$tmp/err" || { cat "$tmp/err"; exit 1; }
  done
  $py - "$tmp/progress.ndjson" <<'PY'
import json, sys
text = open(sys.argv[1]).read()
assert text.endswith("\n"), "last line not complete"
ev = [json.loads(l) for l in text.splitlines()]
kinds = [e["event"] for e in ev]
assert kinds.count("start") == 2 and kinds.count("done") == 2, kinds
half = kinds.index("done") + 1
assert kinds[half] == "start" and kinds[-1] == "done", kinds
assert all(e["state"] == "completed" for e in ev if e["event"] == "done")
assert [e for e in ev if e["event"] == "progress"][-1]["step"] == 60
print("progress file ok:", len(ev), "events from two runs")
PY
  if "$spflow" run "$tmp/short.json" --out "$tmp/b" --progress "ndjson:@$tmp/no/such/dir/p" 2> "$tmp/err"; then
    echo "an unwritable progress file was accepted"; exit 1
  fi
  grep -q "cannot append to" "$tmp/err" || { cat "$tmp/err"; exit 1; }
  ;;
sigterm)
  "$spflow" run "$tmp/job.json" --out "$tmp/whole" --threads 1 --progress none 2> /dev/null
  sed 's/"steps": 400/"steps": 100000/' "$tmp/job.json" > "$tmp/long.json"
  "$spflow" run "$tmp/long.json" --out "$tmp/split" --threads 1 --progress ndjson:3 3> "$tmp/p.ndjson" 2> "$tmp/err" &
  pid=$!
  for i in $(seq 1 200); do grep -q '"event":"progress","step":[1-9]' "$tmp/p.ndjson" 2> /dev/null && break; sleep 0.05; done
  kill -TERM $pid
  set +e
  wait $pid
  rc=$?
  set -e
  [ $rc -eq 143 ] || { echo "exit status $rc, expected 143"; cat "$tmp/err"; exit 1; }
  [ -s "$tmp/split/checkpoint.h5" ] || { echo "no checkpoint after SIGTERM"; exit 1; }
  grep -q '"state":"cancelled"' "$tmp/p.ndjson" || { echo "no cancelled done event"; exit 1; }
  stopped=$(tail -1 "$tmp/split/observables.csv" | cut -d, -f1)
  echo "stopped at step $stopped"
  [ "$stopped" -lt 400 ] || { echo "ran past 400 before the signal: test inconclusive"; exit 1; }
  "$spflow" run "$tmp/job.json" --out "$tmp/split" --threads 1 --progress none \
    --resume "$tmp/split/checkpoint.h5" 2> "$tmp/err2" || { cat "$tmp/err2"; exit 1; }
  cmp "$tmp/whole/observables.csv" "$tmp/split/observables.csv" || { echo "observables differ after resume"; exit 1; }
  grep -q "stop requested" "$tmp/split/log.txt"
  echo "resume after SIGTERM equals the uninterrupted run"
  ;;
invalid)
  echo '{"mode": "navier_stokes", "mesh": {"n": [16, 15, 16]}, "steps": 2.5}' > "$tmp/bad.json"
  set +e
  "$spflow" run "$tmp/bad.json" --out "$tmp/b" 2> "$tmp/err"
  rc=$?
  set -e
  [ $rc -eq 2 ] || { echo "exit $rc"; exit 1; }
  grep -q "/mesh/n/1" "$tmp/err" && grep -q "/steps" "$tmp/err" || { cat "$tmp/err"; exit 1; }
  [ ! -e "$tmp/b" ] || { echo "a rejected job left an output directory"; exit 1; }
  ;;
mode)
  echo '{"mode": "electrolyte", "mesh": {"n": [16, 16, 16]}, "steps": 10, "electrolyte": {"salt": {"debye_length": 4}}}' > "$tmp/e.json"
  set +e
  "$spflow" run "$tmp/e.json" --out "$tmp/e" --progress none 2> "$tmp/err"
  rc=$?
  set -e
  if grep -q "not implemented" "$tmp/err"; then
    [ $rc -eq 2 ] && grep -q electrolyte "$tmp/err" || { cat "$tmp/err"; exit 1; }
  else
    [ $rc -eq 0 ] || { echo "electrolyte run failed: $rc"; cat "$tmp/err"; exit 1; }
  fi
  ;;
fields)
  # every output field a spec can ask for lands in result.h5 (and the XDMF)
  cat > "$tmp/e.json" <<'JSON'
{"mode": "electrolyte", "mesh": {"n": [20, 16, 12]}, "fluid": {"fix_cell": [true, true, true]},
 "electrolyte": {"salt": {"debye_length": 4}, "field": {"type": "dc", "E": [0.05, 0, 0]}},
 "particles": {"radius": 3, "xi": 2, "species": [{"count": 1, "charge": -5}],
               "init": {"type": "user", "particles": [{"r": [10, 8, 6]}]}},
 "steps": 4, "output": {"every": 2,
   "fields": ["velocity", "phi", "pressure", "charge", "potential", "ions"]}}
JSON
  "$spflow" run "$tmp/e.json" --out "$tmp/f" --threads 1 --progress none 2> "$tmp/err" || { cat "$tmp/err"; exit 1; }
  $py - "$tmp/f" <<'PY'
import sys, h5py
f = h5py.File(sys.argv[1] + "/result.h5", "r")
g = f["fields/step_00000004"]
want = {"u": (12, 16, 20, 3), "phi": (12, 16, 20), "pressure": (12, 16, 20),
        "charge": (12, 16, 20), "potential": (12, 16, 20), "ion_0": (12, 16, 20), "ion_1": (12, 16, 20)}
for k, shp in want.items():
    assert k in g, "missing field %s (have %s)" % (k, list(g.keys()))
    assert g[k].shape == shp, (k, g[k].shape)
# the charge density is negative near the (negative) particle, the potential too
import numpy as np
assert g["potential"][6, 8, 10] < 0 and float(np.abs(g["charge"][:]).max()) > 0
x = open(sys.argv[1] + "/result.xmf").read()
for k in want:
    assert ('Name="%s"' % k) in x, "XDMF lacks " + k
print("fields ok")
PY
  ;;
refuse)
  sed 's/"steps": 400/"steps": 4/' "$tmp/job.json" > "$tmp/short.json"
  mkdir "$tmp/r"
  cp "$tmp/short.json" "$tmp/r/job.json" # the job document may live in --out
  "$spflow" run "$tmp/r/job.json" --out "$tmp/r" --threads 1 --progress none 2> "$tmp/err" ||
    { cat "$tmp/err"; exit 1; }
  cp "$tmp/r/observables.csv" "$tmp/obs.before"
  touch -d '2000-01-01' "$tmp/r/observables.csv"
  set +e
  "$spflow" run "$tmp/short.json" --out "$tmp/r" --threads 1 --progress none 2> "$tmp/err"
  rc=$?
  set -e
  [ $rc -eq 2 ] || { echo "second run into the same --out: exit $rc, expected 2"; exit 1; }
  grep -q "already holds the results" "$tmp/err" && grep -q -- "--force" "$tmp/err" &&
    grep -q -- "--resume" "$tmp/err" || { cat "$tmp/err"; exit 1; }
  [ "$(stat -c %Y "$tmp/r/observables.csv")" = "$(date -d 2000-01-01 +%s)" ] ||
    { echo "the refused run touched observables.csv"; exit 1; }
  "$spflow" run "$tmp/short.json" --out "$tmp/r" --threads 1 --progress none --force 2> "$tmp/err" ||
    { cat "$tmp/err"; exit 1; }
  cmp "$tmp/obs.before" "$tmp/r/observables.csv"
  sed 's/"steps": 4/"steps": 8/' "$tmp/short.json" > "$tmp/longer.json"
  "$spflow" run "$tmp/longer.json" --out "$tmp/r" --threads 1 --progress none \
    --resume "$tmp/r/checkpoint.h5" 2> "$tmp/err" || { cat "$tmp/err"; exit 1; }
  [ "$(tail -1 "$tmp/r/observables.csv" | cut -d, -f1)" = 8 ] || { echo "resume did not reach 8"; exit 1; }
  ;;
threads)
  sed 's/"steps": 400/"steps": 1/' "$tmp/job.json" > "$tmp/one.json"
  runs() { # expected-line env...
    local want="$1"
    shift
    rm -rf "$tmp/t"
    env -u OMP_NUM_THREADS -u SLURM_CPUS_PER_TASK "$@" "$spflow" run "$tmp/one.json" --out "$tmp/t" \
      --progress none 2> "$tmp/err" || { cat "$tmp/err"; exit 1; }
    grep -qx "spflow run: $want" "$tmp/err" || { echo "want '$want' for $*:"; cat "$tmp/err"; exit 1; }
  }
  runs "1 thread (OMP_NUM_THREADS)" OMP_NUM_THREADS=1
  runs "2 threads (OMP_NUM_THREADS)" OMP_NUM_THREADS=2,1 SLURM_CPUS_PER_TASK=1
  runs "2 threads (SLURM_CPUS_PER_TASK)" SLURM_CPUS_PER_TASK=2
  runs "one thread per core"
  rm -rf "$tmp/t"
  OMP_NUM_THREADS=2 "$spflow" run "$tmp/one.json" --out "$tmp/t" --threads 1 --progress none 2> "$tmp/err"
  grep -qx "spflow run: 1 thread (--threads)" "$tmp/err" || { cat "$tmp/err"; exit 1; }
  set +e
  "$spflow" run "$tmp/one.json" --out "$tmp/t2" --threads zero 2> "$tmp/err"
  rc=$?
  set -e
  [ $rc -eq 2 ] && grep -q "positive integer" "$tmp/err" || { echo "--threads zero: $rc"; exit 1; }
  ;;
help)
  # a listening socket that counts connections stands in for a daemon
  $py - "$spflow" "$tmp" <<'PY'
import os, socket, subprocess, sys
spflow, tmp = sys.argv[1], sys.argv[2]
s = socket.socket()
s.bind(("127.0.0.1", 0))
s.listen(16)
s.setblocking(False)
port = s.getsockname()[1]
os.makedirs(tmp + "/data")
open(tmp + "/data/port", "w").write("%d\n" % port)
open(tmp + "/data/token", "w").write("t" * 32 + "\n")
env = dict(os.environ, SPFLOW_DATA=tmp + "/data", SPFLOW_URL="http://127.0.0.1:%d" % port,
           SPFLOW_TOKEN="t" * 32)
for cmd in ["run", "validate", "schema", "import-udf", "analyze", "submit", "status", "watch",
            "fetch"]:
    for flag in ["-h", "--help"]:
        args = [spflow, cmd, flag] + (["JOB"] if cmd in ("submit", "status") else [])
        p = subprocess.run(args, capture_output=True, env=env, timeout=10)
        out = p.stdout.decode()
        assert p.returncode == 0, (cmd, flag, p.returncode, p.stderr)
        assert out.startswith("usage: spflow " + cmd), (cmd, out[:80])
        assert "environment" in out and ("options" in out or cmd == "watch"), (cmd, out)
try:
    s.accept()
    raise SystemExit("a --help contacted the daemon")
except BlockingIOError:
    pass
p = subprocess.run([spflow, "--help"], capture_output=True, timeout=10)
assert p.returncode == 0 and b"SPFLOW_DATA" in p.stdout
print("help ok")
PY
  ;;
nonode)
  # scripts/deps in a copy of the tree whose web/ has a lockfile and no
  # node_modules; npm and node on PATH record that they ran
  here=$(cd "$(dirname "$0")/../.." && pwd)
  mkdir -p "$tmp/repo/scripts" "$tmp/repo/web" "$tmp/bin"
  cp "$here/scripts/deps" "$tmp/repo/scripts/"
  echo '{}' > "$tmp/repo/web/package-lock.json"
  for t in npm node; do printf '#!/bin/sh\necho "$0 $*" >> %s/ran\nexit 1\n' "$tmp" > "$tmp/bin/$t"; done
  chmod +x "$tmp/bin/npm" "$tmp/bin/node"
  PATH="$tmp/bin:$PATH" SP_WITH_NODE=0 "$tmp/repo/scripts/deps" > "$tmp/out" 2>&1 || { cat "$tmp/out"; exit 1; }
  PATH="$tmp/bin:$PATH" SP_WITH_NODE=0 "$tmp/repo/scripts/deps" --build >> "$tmp/out" 2>&1 || { cat "$tmp/out"; exit 1; }
  PATH="$tmp/bin:$PATH" "$tmp/repo/scripts/deps" --build >> "$tmp/out" 2>&1 || { cat "$tmp/out"; exit 1; }
  [ ! -e "$tmp/ran" ] || { echo "npm/node ran with SP_WITH_NODE=0 or --build:"; cat "$tmp/ran"; exit 1; }
  # the control: with Node the same tree runs npm ci (the fake fails)
  set +e
  PATH="$tmp/bin:$PATH" "$tmp/repo/scripts/deps" >> "$tmp/out" 2>&1
  set -e
  grep -q "npm ci" "$tmp/ran" || { echo "control: npm ci did not run"; cat "$tmp/out"; exit 1; }
  ;;
h5)
  for c in default 0; do
    extra=''
    [ $c = 0 ] && extra=', "compression": 0'
    cat > "$tmp/h$c.json" <<JSON
{"mode": "navier_stokes", "mesh": {"n": [16, 16, 16]}, "fluid": {"fix_cell": [true, true, true]},
 "particles": {"radius": 3, "xi": 2, "species": [{"count": 1, "torque": [0, 0, 0.5]}],
               "init": {"type": "user", "particles": [{"r": [8, 8, 8]}]}},
 "steps": 40, "output": {"every": 20, "formats": ["hdf5", "vtk"], "fields": ["velocity", "phi", "pressure"]$extra}}
JSON
    "$spflow" run "$tmp/h$c.json" --out "$tmp/h$c" --threads 1 --progress none 2> "$tmp/err" || { cat "$tmp/err"; exit 1; }
  done
  $py - "$tmp" <<'PY'
import sys, re, h5py, numpy as np
tmp = sys.argv[1]
a = h5py.File(tmp + "/hdefault/result.h5", "r")
b = h5py.File(tmp + "/h0/result.h5", "r")
units = {"u": b"dx/tau", "phi": b"1", "pressure": b"eta/tau"}
for k, un in units.items():
    x, y = a["fields/step_00000040/" + k], b["fields/step_00000040/" + k]
    assert x.compression == "gzip" and x.compression_opts == 4 and x.shuffle and x.chunks, (k, x.compression, x.chunks)
    assert y.compression is None and y.chunks is None, (k, y.compression, y.chunks)
    assert np.array_equal(x[:], y[:]), k + ": compressed numbers differ"
    assert x.attrs["units"] == un and y.attrs["units"] == un, (k, x.attrs["units"])
pc = a["particles/colloids"]
assert pc["velocity/value"].attrs["unit"] == b"dx/tau" and pc["position/value"].attrs["unit"] == b"dx"
q = pc["orientation/value"][:]
assert q.shape == (3, 1, 4), q.shape
assert abs(np.linalg.norm(q[-1, 0]) - 1) < 1e-12 and q[-1, 0, 3] > 1e-4, q[-1, 0]  # turned about +z
assert np.array_equal(q[0, 0], [1, 0, 0, 0]), q[0, 0]
x = open(tmp + "/hdefault/vtk/particles_00000040.vtp", "rb").read()
m = re.search(rb'<DataArray type="Float64" Name="orientation" NumberOfComponents="4"', x)
assert m, "no orientation array in the VTK particle file"
import os
sa, sb = os.path.getsize(tmp + "/hdefault/result.h5"), os.path.getsize(tmp + "/h0/result.h5")
assert sa < 0.8 * sb, ("compressed result.h5 not smaller", sa, sb)
print("h5 ok: quaternion at step 40", q[-1, 0], "; result.h5 %d -> %d bytes (%.2fx)" % (sb, sa, sb / sa))
PY
  sed 's/"every": 20,/"every": 20, "compression": 10,/' "$tmp/h0.json" > "$tmp/bad.json"
  set +e
  "$spflow" validate "$tmp/bad.json" 2> "$tmp/err"
  rc=$?
  set -e
  [ $rc -eq 2 ] && grep -q "/output/compression" "$tmp/err" || { echo "compression 10: $rc"; cat "$tmp/err"; exit 1; }
  ;;
udf)
  udf=$(cd "$(dirname "$0")" && pwd)/udf
  for f in sediment shear electrophoresis saltfree_ac chain; do
    set +e
    "$spflow" import-udf "$udf/$f.udf" > "$tmp/$f.json" 2> "$tmp/$f.err"
    echo $? > "$tmp/$f.rc"
    set -e
  done
  set +e
  "$spflow" import-udf "$udf/saltfree_ac.udf" --strict > /dev/null 2>&1
  strict=$?
  "$spflow" import-udf "$udf/sediment.udf" --strict > /dev/null 2>&1
  strict_clean=$?
  set -e
  [ $strict -eq 2 ] && [ $strict_clean -eq 0 ] || { echo "--strict: $strict $strict_clean"; exit 1; }
  $py - "$tmp" <<'PY'
import json, sys
tmp = sys.argv[1]
def load(f):
    rc = int(open("%s/%s.rc" % (tmp, f)).read())
    err = open("%s/%s.err" % (tmp, f)).read()
    doc = json.load(open("%s/%s.json" % (tmp, f))) if rc == 0 else None
    return rc, doc, err
def sub(doc, want, path=""):
    for k, v in want.items():
        assert k in doc, "%s%s missing in %s" % (path, k, json.dumps(doc))
        if isinstance(v, dict):
            sub(doc[k], v, path + k + "/")
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            assert len(doc[k]) == len(v), "%s%s: %d items" % (path, k, len(doc[k]))
            for i, (a, b) in enumerate(zip(doc[k], v)):
                sub(a, b, "%s%s/%d/" % (path, k, i))
        else:
            assert doc[k] == v, "%s%s = %r, want %r" % (path, k, doc[k], v)
rc, d, err = load("sediment")
assert rc == 0, err
sub(d, {"mode": "navier_stokes", "mesh": {"n": [32, 32, 32], "dx": 1},
        "fluid": {"rho": 1, "eta": 1, "advection": True, "fix_cell": [True, True, True]},
        "particles": {"radius": 4, "xi": 2, "species": [{"count": 4, "mass_ratio": 1.5}],
                      "rotation": True, "lj": {"epsilon": 1, "powers": "36:18", "truncate": "repulsive"},
                      "init": {"type": "random_walk", "iterations": 50}},
        "gravity": {"g": 0.002, "direction": "-y"}, "time": {"dt": "auto", "factor": 0.5},
        "steps": 2000, "output": {"every": 100, "formats": ["hdf5", "vtk"]}})
assert "not mapped" not in err, err
rc, d, err = load("shear")
assert rc == 0, err
sub(d, {"mode": "shear", "mesh": {"n": [32, 64, 32]}, "shear": {"rate": 0.01},
        "particles": {"radius": 4, "xi": 1, "species": [{"count": 32, "mass_ratio": 1}],
                      "rotation": False, "init": {"type": "fcc"}},
        "time": {"dt": 0.05}, "steps": 500, "output": {"every": 50, "formats": ["hdf5"]}})
assert "gravity" not in d and "not mapped" not in err, err
rc, d, err = load("electrophoresis")
assert rc == 0, err
sub(d, {"mode": "electrolyte",
        "electrolyte": {"kT": 0.25, "dielectric": 50, "init_profile": "poisson_boltzmann",
                        "salt": {"valence": [1, -1], "onsager": [0.5, 0.25], "debye_length": 4},
                        "field": {"type": "dc", "E": [0.05, 0, 0]}},
        "particles": {"species": [{"count": 1, "charge": -20}],
                      "init": {"type": "user", "particles": [{"r": [16, 16, 16], "v": [0, 0, 0],
                                                              "omega": [0, 0, 0]}]}},
        "steps": 50})
assert "not mapped" not in err, err
rc, d, err = load("saltfree_ac")
assert rc == 0, err
sub(d, {"fluid": {"eta": 2, "advection": False},
        "electrolyte": {"salt": None, "counterion": {"valence": 1, "onsager": 0.5},
                        "field": {"type": "ac", "E": [0, 0.02, 0], "frequency": 0.001}},
        "particles": {"radius": 3, "species": [{"count": 2, "charge": -10}, {"count": 2, "charge": -5}],
                      "lj": {"powers": "24:12", "truncate": "none"}, "init": {"type": "bcc"}}})
lines = [l for l in err.splitlines() if "not mapped" in l and ":" in l]
named = sorted(l.split("not mapped ")[1].split(" = ")[0] for l in lines if " = " in l)
assert named == ["constitutive_eq.Electrolyte.alpha_v", "switch.SLIP_tol"], named
assert "2 options not mapped" in err, err
rc, d, err = load("chain")
assert rc == 2, rc
assert "object_type = chain" in err and "resume.Calculation = CONTINUE" in err, err
print("udf ok")
PY
  # a converted document runs
  $py -c "import json,sys; d=json.load(open(sys.argv[1])); d['steps']=2; d['output']['formats']=['hdf5']; json.dump(d,open(sys.argv[2],'w'))" \
    "$tmp/sediment.json" "$tmp/sediment2.json"
  "$spflow" run "$tmp/sediment2.json" --out "$tmp/sed" --threads 1 --progress none 2> "$tmp/err" ||
    { cat "$tmp/err"; exit 1; }
  # a broken file names the line
  printf '\\begin{data}\nA: {1, 2\n\\end{data}\n' > "$tmp/bad.udf"
  set +e
  "$spflow" import-udf "$tmp/bad.udf" > /dev/null 2> "$tmp/err"
  rc=$?
  set -e
  [ $rc -eq 2 ] && grep -q "bad.udf:[23]: missing '}'" "$tmp/err" || { echo "bad udf: $rc"; cat "$tmp/err"; exit 1; }
  ;;
trajectory)
  # particle frames every 4 steps, field snapshots every 20 (30 for the
  # second run: frames at their own interval, xmf lists the common steps)
  for pe in 4 0; do
    cat > "$tmp/t$pe.json" <<JSON
{"mode": "navier_stokes", "mesh": {"n": [16, 16, 16]}, "fluid": {"fix_cell": [true, true, true]},
 "particles": {"radius": 3, "xi": 2, "species": [{"count": 2, "mass_ratio": 2}]},
 "gravity": {"g": 0.02}, "steps": 40, "seed": 7,
 "output": {"every": 20, "particles_every": $pe, "checkpoint_every": 20}}
JSON
  done
  "$spflow" run "$tmp/t4.json" --out "$tmp/w" --threads 1 --progress none > /dev/null
  sed 's/"steps": 40/"steps": 20/' "$tmp/t4.json" > "$tmp/t4h.json"
  "$spflow" run "$tmp/t4h.json" --out "$tmp/s" --threads 1 --progress none > /dev/null
  "$spflow" run "$tmp/t4.json" --out "$tmp/s" --resume "$tmp/s/checkpoint.h5" --threads 1 \
    --progress none > /dev/null
  "$spflow" run "$tmp/t0.json" --out "$tmp/z" --threads 1 --progress none > /dev/null
  $py "$(dirname "$0")/h5md_check.py" "$tmp/w/result.h5"
  $py - "$tmp" <<'PY'
import json, sys
import h5py, numpy as np
import xml.dom.minidom as m
t = sys.argv[1]
w, s, z = (h5py.File(t + "/" + d + "/result.h5", "r") for d in "wsz")
c = w["particles/colloids"]
steps = list(c["position/step"][...])
assert steps == list(range(0, 41, 4)), steps
assert list(w["fields/index/step"][...]) == [0, 20, 40]
for el in ("position", "image", "velocity", "omega", "orientation", "force", "torque"):
    assert c[el + "/value"].shape[0] == len(steps), el
    # resumed at step 20: the same frames, none twice, bit for bit
    assert (s["particles/colloids/" + el + "/value"][...] == c[el + "/value"][...]).all(), el
assert list(s["particles/colloids/position/step"][...]) == steps
assert np.array_equal(s["particles/colloids/position/time"][...], c["position/time"][...])
# particles_every = 0: no particle frames, the fields as before
assert z["particles/colloids/position/value"].shape[0] == 0
assert list(z["fields/index/step"][...]) == [0, 20, 40]
# result.xmf: the particle frames at snapshot steps, hyperslabs inside the datasets
doc = m.parse(t + "/w/result.xmf")
grids = [g.getAttribute("Name") for g in doc.getElementsByTagName("Grid")]
assert [g for g in grids if g.startswith("colloids_")] == ["colloids_%08d" % k for k in (0, 20, 40)]
for it in doc.getElementsByTagName("DataItem"):
    if it.getAttribute("Format") == "HDF":
        path = it.firstChild.data.strip().split(":")[1]
        dims = tuple(int(v) for v in it.getAttribute("Dimensions").split())
        assert w[path].shape == dims, (path, w[path].shape, dims)
# the analysis written at the end of the run
a = json.load(open(t + "/w/analysis.json"))
assert a["frames"] == 11 and a["frames_used"] == 11 and a["frame_interval_steps"] == 4, a
assert a["msd_fit"]["points"] >= 2 and a["msd_fit"]["D"] > 0, a["msd_fit"]
rows = open(t + "/w/msd.csv").read().splitlines()
assert rows[0] == "lag,lag_time,msd_x,msd_y,msd_z,msd,samples" and len(rows) == 12, rows[:2]
r1 = [float(v) for v in rows[2].split(",")]
assert r1[0] == 1 and r1[6] == 2 * 10 and r1[5] > 0
vac = open(t + "/w/vacf.csv").read().splitlines()
assert vac[0] == "lag,lag_time,vacf,vacf_normalised,wacf,wacf_normalised,samples"
assert float(vac[1].split(",")[3]) == 1.0
print("trajectory ok: frames", steps, "D", a["msd_fit"]["D"])
PY
  grep -q "trajectory analysis of 11 frames" "$tmp/w/log.txt" || { echo "no analysis in the log"; exit 1; }
  [ ! -e "$tmp/z/msd.csv" ] || { echo "particles_every 0 wrote msd.csv"; exit 1; }
  # spflow analyze: the same files again, a window, and its errors
  rm "$tmp/w/msd.csv"
  "$spflow" analyze "$tmp/w" --fit-from 0 --fit-to 1e9 > "$tmp/out"
  grep -q "11 of 11 particle frames (every 4 steps), 11 lags" "$tmp/out" && [ -s "$tmp/w/msd.csv" ] \
    || { cat "$tmp/out"; exit 1; }
  set +e
  "$spflow" analyze "$tmp/nope" 2> "$tmp/err"; rc1=$?
  "$spflow" analyze "$tmp/z" 2> "$tmp/err2"; rc2=$?
  "$spflow" analyze "$tmp/w" --fit-to 2> /dev/null; rc3=$?
  set -e
  [ $rc1 = 2 ] && grep -q "nope: No such file" "$tmp/err" || { echo "bad dir: $rc1"; cat "$tmp/err"; exit 1; }
  [ $rc2 = 1 ] && grep -q "no particle frames" "$tmp/err2" || { echo "no frames: $rc2"; cat "$tmp/err2"; exit 1; }
  [ $rc3 = 2 ] || { echo "--fit-to without a value: $rc3"; exit 1; }
  ;;
*) echo "unknown case $what"; exit 2 ;;
esac
echo "ok $what"
