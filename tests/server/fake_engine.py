#!/usr/bin/env python3
"""A stand-in for `spflow run` used by the daemon tests (spflowd --engine).

    fake_engine.py run JOB.json --out DIR --progress ndjson:FD|ndjson:@FILE
                   [--resume CKPT | --force] [--threads N]

It follows the engine contract: NDJSON events on FD or appended to FILE (start, progress,
snapshot, checkpoint, done), human lines on stderr and in DIR/log.txt, the
output files (spec.json, observables.csv, summary.json, log.txt, result.h5,
result.xmf, vtk/ when asked, checkpoint.h5), exit 0 completed, 1 failed,
2 bad usage, 143 after SIGTERM (with a checkpoint written first).

Behaviour is chosen by the job's "name" (the spec must stay valid for the
real parser), as ';'-separated options, e.g. "fake:delay=0.05;fail_at=3":
  delay=S      seconds per step (default 0.02)
  fail_at=K    exit 1 with an error at step K
  grow=BYTES   append BYTES to DIR/big.bin every step (disk quota test)
  ckpt=K       checkpoint every K steps (default: output.checkpoint_every or 5)
  ignore_term  ignore SIGTERM (grace-period test)
If $SPFLOW_TEST_MKH5 names the mkh5 helper, result.h5 is a real HDF5 file.
"""
import json
import os
import signal
import subprocess
import sys
import time

stop = False


def on_term(signum, frame):
    global stop
    stop = True


def main(argv):
    if len(argv) < 2 or argv[1] != "run":
        print("fake_engine: usage: run JOB.json --out DIR ...", file=sys.stderr)
        return 2
    spec_path = argv[2]
    out = None
    fd = None
    progress_file = None
    resume = None
    i = 3
    while i < len(argv):
        a = argv[i]
        if a == "--out":
            out = argv[i + 1]
        elif a == "--progress":
            p = argv[i + 1]
            if p.startswith("ndjson:@"):
                progress_file = p[8:]
            elif p.startswith("ndjson:"):
                fd = int(p.split(":", 1)[1])
        elif a == "--resume":
            resume = argv[i + 1]
        elif a == "--threads":
            pass
        elif a == "--force":
            i += 1
            continue
        else:
            print("fake_engine: unknown option " + a, file=sys.stderr)
            return 2
        i += 2
    spec = json.load(open(spec_path))
    name = spec.get("name", "")
    opts = {}
    if name.startswith("fake:"):
        for part in name[5:].split(";"):
            if "=" in part:
                k, v = part.split("=", 1)
                opts[k] = v
            elif part:
                opts[part] = "1"
    delay = float(opts.get("delay", "0.02"))
    steps = int(spec["steps"])
    outp = spec.get("output", {})
    every = int(outp.get("every", max(1, steps // 10)))
    ckpt_every = int(opts.get("ckpt", outp.get("checkpoint_every", 5)))
    vtk = "vtk" in outp.get("formats", [])
    signal.signal(signal.SIGTERM, signal.SIG_IGN if "ignore_term" in opts else on_term)
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "fake.pid"), "w") as f:
        f.write(str(os.getpid()))
    prog = os.fdopen(fd, "w", buffering=1) if fd is not None else None
    if progress_file is not None:
        prog = open(progress_file, "a", buffering=1)
    logf = open(os.path.join(out, "log.txt"), "a")

    def emit(obj):
        if prog is None:
            return
        try:
            prog.write(json.dumps(obj) + "\n")
            prog.flush()
        except (BrokenPipeError, OSError):
            pass  # the daemon died: keep running, as a real engine would

    def log(line):
        print(line, file=sys.stderr, flush=True)
        logf.write(line + "\n")
        logf.flush()

    def checkpoint(step):
        tmp = os.path.join(out, "checkpoint.h5.tmp")
        with open(tmp, "w") as f:
            f.write("fake checkpoint\nstep=%d\n" % step)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, os.path.join(out, "checkpoint.h5"))
        emit({"event": "checkpoint", "step": step, "path": "checkpoint.h5"})

    start = 0
    if resume:
        for line in open(resume):
            if line.startswith("step="):
                start = int(line[5:])
        log("resumed from %s at step %d" % (resume, start))
    with open(os.path.join(out, "spec.json"), "w") as f:
        json.dump(spec, f)
    obs_path = os.path.join(out, "observables.csv")
    if start == 0 or not os.path.exists(obs_path):
        with open(obs_path, "w") as f:
            f.write("step,time,kinetic_energy,max_divergence\n")
    else:  # keep rows up to the checkpoint, as the real engine does
        rows = open(obs_path).read().splitlines()
        keep = [rows[0]] + [r for r in rows[1:] if r and int(r.split(",")[0]) <= start]
        with open(obs_path, "w") as f:
            f.write("\n".join(keep) + "\n")
    dt = 0.5
    emit({"event": "start", "step": start, "steps": steps, "time": start * dt})
    log("fake engine: steps %d..%d" % (start, steps))
    if not resume:  # the initial state is a snapshot, as in the real engine
        if vtk:
            os.makedirs(os.path.join(out, "vtk"), exist_ok=True)
            with open(os.path.join(out, "vtk", "fields_%08d.vti" % 0), "w") as f:
                f.write("<VTKFile type=\"ImageData\"/>\n")
        emit({"event": "snapshot", "step": 0, "time": 0.0})
    t0 = time.time()
    step = start
    while step < steps:
        if stop:
            checkpoint(step)
            log("stopped by SIGTERM at step %d" % step)
            emit({"event": "done", "state": "cancelled", "step": step})
            return 143
        time.sleep(delay)
        step += 1
        if "fail_at" in opts and step == int(opts["fail_at"]):
            log("blow-up at step %d" % step)
            emit({"event": "done", "state": "failed", "step": step,
                  "error": "numerical blow-up at step %d (kinetic_energy is NaN)" % step})
            return 1
        if "grow" in opts:
            with open(os.path.join(out, "big.bin"), "ab") as f:
                f.write(b"\0" * int(opts["grow"]))
        ke = 1.0 / (1 + step)
        with open(obs_path, "a") as f:
            f.write("%d,%.17g,%.17g,%.17g\n" % (step, step * dt, ke, 1e-15))
        el = time.time() - t0
        rate = (step - start) / el if el > 0 else 0.0
        emit({"event": "progress", "step": step, "steps": steps, "time": step * dt,
              "fraction": step / steps, "steps_per_s": rate,
              "eta_s": (steps - step) / rate if rate > 0 else 0,
              "observables": {"kinetic_energy": ke, "max_divergence": 1e-15}})
        if step % every == 0:
            if vtk:
                os.makedirs(os.path.join(out, "vtk"), exist_ok=True)
                with open(os.path.join(out, "vtk", "fields_%08d.vti" % step), "w") as f:
                    f.write("<VTKFile type=\"ImageData\"/>\n")
            emit({"event": "snapshot", "step": step, "time": step * dt})
            log("snapshot at step %d" % step)
        if ckpt_every > 0 and step % ckpt_every == 0 and step < steps:
            checkpoint(step)
    checkpoint(step)
    mkh5 = os.environ.get("SPFLOW_TEST_MKH5")
    h5 = os.path.join(out, "result.h5")
    if mkh5:
        subprocess.run([mkh5, h5], check=True)
    else:
        with open(h5, "wb") as f:
            f.write(b"\x89HDF\r\n\x1a\n" + os.urandom(5000))
    with open(os.path.join(out, "result.xmf"), "w") as f:
        f.write("<?xml version=\"1.0\" ?>\n<Xdmf Version=\"2.0\"/>\n")
    if vtk:
        os.makedirs(os.path.join(out, "vtk"), exist_ok=True)
        with open(os.path.join(out, "vtk", "fields.pvd"), "w") as f:
            f.write("<VTKFile type=\"Collection\"/>\n")
    with open(os.path.join(out, "summary.json"), "w") as f:
        json.dump({"steps": steps, "resumed_from": start if resume else None}, f)
    log("done")
    emit({"event": "done", "state": "completed", "step": step})
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
