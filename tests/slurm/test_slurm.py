#!/usr/bin/env python3
"""spflowd's execution backends against a real engine (issue 11), and the
slurm backend against a real one-node Slurm cluster (cluster.py; ctest label
`slurm`).  Each test prints the state sequence it saw, with the seconds since
submit, e.g.  queued(0.0) queued:Priority(0.6) running(2.1) completed(6.3).

  submit    resources {backend: slurm, ranks: 1}: queued -> running -> at least
            3 progress events with increasing step -> completed; the files in
            the manifest; job.sbatch asked for what resources said
  cancel    cancel while running -> cancelled with checkpoint.h5; resume ->
            completed, observables.csv equal to an uninterrupted run's
  walltime  walltime 60 s, --slurm-grace 59: Slurm's SIGTERM -> interrupted ->
            resubmitted with --resume -> completed (Slurm checks time limits
            every 30 s, so this one takes about a minute; it runs the fake
            engine, whose steps take 0.1 s on any machine)
  kill9     kill -9 of the daemon while the Slurm job runs; restart -> the job
            is re-attached (same Slurm id, never cancelled), its progress goes
            on from the saved offset, completed
  ranks2    ranks: 2 through Slurm (srun, 2 tasks) -- skipped (77) while the
            engine refuses more than one rank, which is checked by running it
  local_ranks2  ranks: 2 on the local backend (mpirun -np 2) -- the same
  local_resources  the local backend without Slurm: resources are validated
            (JSON pointers), echoed with the daemon's defaults, threads reach
            the engine, a backend the daemon does not offer is refused
"""
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "server"))
import cluster  # noqa: E402
from test_server import Daemon, Fail, check  # noqa: E402

SKIP = 77
SPFLOW = os.environ.get("SPFLOW")
MPIRUN = os.environ.get("MPIRUN", "mpirun")


def job_spec(steps, name="slurm", **resources):
    s = {"name": name, "mode": "navier_stokes", "mesh": {"n": [16, 16, 16]},
         "particles": {"radius": 3, "xi": 2, "species": [{"count": 2, "mass_ratio": 2}]},
         "gravity": {"g": 0.01}, "steps": steps, "seed": 7,
         "output": {"every": 1000, "checkpoint_every": 500}}
    if resources:
        s["resources"] = resources
    return s


class States:
    """Follows one job by polling GET /jobs/{id} every 0.05 s: its sequence
    of states (with the scheduler's reason while queued), each with the
    seconds since the watch started."""

    def __init__(self, d, jid):
        self.d, self.jid = d, jid
        self.t0 = time.time()
        self.seq = []
        self.steps = []
        self.stop = False
        self.th = threading.Thread(target=self.run, daemon=True)
        self.th.start()

    def run(self):
        while not self.stop:
            try:
                j = self.d.job(self.jid)
            except Exception:
                time.sleep(0.1)  # the daemon is being restarted
                continue
            label = j["state"] + (":" + j["reason"] if j["state"] == "queued" and j.get("reason")
                                  else "")
            if not self.seq or self.seq[-1][0] != label:
                self.seq.append((label, time.time() - self.t0))
            p = j.get("progress") or {}
            if "step" in p and (not self.steps or self.steps[-1] != p["step"]):
                self.steps.append(p["step"])
            time.sleep(0.05)

    def first(self, state):
        for label, t in self.seq:
            if label.split(":")[0] == state:
                return t
        return None

    def done(self):
        time.sleep(0.2)
        self.stop = True
        self.th.join(5)
        return self

    def text(self):
        return " ".join("%s(%.1f)" % (s, t) for s, t in self.seq)


def sse_progress(d, jid, out, timeout=120):
    """Collect the job's SSE events (type, data) into out until it ends."""
    def reader():
        c = d.conn(timeout=timeout)
        c.request("GET", "/api/v1/jobs/%s/events" % jid,
                  headers={"Authorization": "Bearer " + d.token})
        r = c.getresponse()
        ev = None
        for raw in r:
            line = raw.decode().rstrip("\n")
            if line.startswith("event:"):
                ev = line[6:].strip()
            elif line.startswith("data:") and ev:
                out.append((ev, json.loads(line[5:])))
            elif not line:
                ev = None
        c.close()
    th = threading.Thread(target=reader, daemon=True)
    th.start()
    return th


def wait(d, jid, states, timeout):
    return d.wait(jid, states, timeout=timeout)


def engine_refuses_ranks(tmp):
    """Whether `mpirun -np 2 spflow run` stops at once with "not
    implemented" (the engine's time step is not distributed yet)."""
    path = os.path.join(tmp, "probe.json")
    json.dump(job_spec(4, name="probe"), open(path, "w"))
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMP_NUM_THREADS="1")
    r = subprocess.run([MPIRUN, "-np", "2", "--oversubscribe", SPFLOW, "run", path, "--out",
                        os.path.join(tmp, "probe"), "--threads", "1"],
                       capture_output=True, text=True, env=env, timeout=120)
    return r.returncode == 2 and "not implemented" in (r.stdout + r.stderr)


def manifest(d, jid):
    r = d.req("GET", "/api/v1/jobs/%s/files" % jid)
    check(r.status == 200, "files: %d" % r.status)
    return {f["name"] for f in r.json()["items"]}


# ---- the tests ---------------------------------------------------------------------


def t_submit(d, c):
    # the first job takes every core of the node, so the second one waits
    # in Slurm with a reason
    jid = d.submit(job_spec(3000, backend="slurm", ranks=1, threads=c.cpus, walltime=600,
                            partition="debug"))
    st = States(d, jid)
    events = []
    th = sse_progress(d, jid, events)
    d.wait(jid, ["running"], timeout=60)
    jid2 = d.submit(job_spec(300, backend="slurm", threads=1))
    st2 = States(d, jid2)
    j = wait(d, jid, ["completed", "failed", "cancelled"], 120)
    st.done()
    th.join(10)
    j2 = wait(d, jid2, ["completed", "failed", "cancelled"], 120)
    st2.done()
    print("submit: states", st.text())
    print("submit: second job's states", st2.text())
    check(j2["state"] == "completed", "second job: %s %s" % (j2["state"], j2["error"]))
    reasons = [s.split(":", 1)[1] for s, _ in st2.seq if s.startswith("queued:")]
    check(any(r in ("Resources", "Priority") for r in reasons),
          "the second job waited with Slurm's reason: %s" % st2.text())
    check(j["state"] == "completed", "state %s: %s" % (j["state"], j["error"]))
    check(j["backend"] == "slurm" and isinstance(j["scheduler_id"], int), "backend/id: %s" % j)
    labels = [s.split(":")[0] for s, _ in st.seq]
    check(labels[0] == "queued" and "running" in labels and labels[-1] == "completed",
          "sequence %s" % labels)
    check(labels.index("running") > 0, "queued before running: %s" % labels)
    prog = [e["step"] for t, e in events if t == "progress"]
    check(len(prog) >= 3 and prog == sorted(prog) and prog[-1] > prog[0],
          "progress events: %s" % prog)
    print("submit: %d progress events, steps %s..%s; submit -> running %.1f s" % (
        len(prog), prog[0], prog[-1], st.first("running")))
    files = manifest(d, jid)
    for f in ("spec.json", "observables.csv", "summary.json", "log.txt", "result.h5",
              "checkpoint.h5", "job.sbatch", "progress.ndjson"):
        check(f in files, "%s not in the manifest: %s" % (f, sorted(files)))
    sb = open(os.path.join(d.data, "jobs", jid, "job.sbatch")).read()
    for want in ("--ntasks=1", "--cpus-per-task=%d" % c.cpus, "--time=0:10:00",
                 "--partition=debug", "--signal=TERM@", "srun --mpi=pmix",
                 "--threads' '%d'" % c.cpus):
        check(want in sb, "job.sbatch lacks %r:\n%s" % (want, sb))
    spec = d.job(jid)["spec"]
    check(spec["resources"]["backend"] == "slurm" and spec["resources"]["ranks"] == 1,
          "echoed resources: %s" % spec.get("resources"))
    info = d.req("GET", "/api/v1/info").json()
    check([b["name"] for b in info["backends"]] == ["local", "slurm"], "info: %s" % info)
    return 0


def uninterrupted(tmp, spec):
    path = os.path.join(tmp, "whole.json")
    json.dump(spec, open(path, "w"))
    out = os.path.join(tmp, "whole")
    subprocess.run([SPFLOW, "run", path, "--out", out, "--threads", "1", "--progress", "none"],
                   check=True, capture_output=True)
    return open(os.path.join(out, "observables.csv")).read()


def t_cancel(d, c):
    s = job_spec(30000, backend="slurm", threads=1)  # ~10 s: the cancel comes well before the end
    jid = d.submit(s)
    st = States(d, jid)
    d.wait_step(jid, 1, timeout=90)
    t_cancel = time.time()
    r = d.req("POST", "/api/v1/jobs/%s/cancel" % jid)
    check(r.status in (200, 202), "cancel: %d" % r.status)
    j = wait(d, jid, ["cancelled", "failed", "completed"], 90)
    cancel_s = time.time() - t_cancel
    st.done()
    print("cancel: states", st.text())
    print("cancel: cancel -> cancelled %.1f s" % cancel_s)
    check(j["state"] == "cancelled", "state %s: %s" % (j["state"], j["error"]))
    check(j["has_checkpoint"] and "checkpoint.h5" in manifest(d, jid), "no checkpoint")
    stopped = d.job(jid)["progress"]["step"]
    check(stopped < 30000, "the run finished before the cancel reached it")
    sid = j["scheduler_id"]
    out = c.run("scontrol", "-o", "show", "job", str(sid))
    check("JobState=CANCELLED" in out, "Slurm state: %s" % out)
    # resume: a new Slurm job from the checkpoint, to the end
    r = d.req("POST", "/api/v1/jobs/%s/resume" % jid, {})
    check(r.status == 201, "resume: %d %s" % (r.status, r.body[:300]))
    st2 = States(d, jid)
    j = wait(d, jid, ["completed", "failed", "cancelled"], 120)
    st2.done()
    print("cancel: resumed from step %d: states %s" % (stopped, st2.text()))
    check(j["state"] == "completed", "resumed: %s %s" % (j["state"], j["error"]))
    check(j["scheduler_id"] != sid, "the resume is a new Slurm job")
    got = open(os.path.join(d.data, "jobs", jid, "observables.csv")).read()
    tmp = tempfile.mkdtemp(prefix="spflow-whole-")
    try:
        want = uninterrupted(tmp, s)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    check(got == want, "observables after cancel + resume differ from the uninterrupted run")
    print("cancel: resume equals the uninterrupted run (%d rows)" % (len(want.splitlines()) - 1))
    return 0


def t_walltime(d, c):
    # Slurm checks time limits every 30 s: a run must outlast that whatever
    # the machine's speed, so this one is the fake engine (the engine's
    # contract: SIGTERM -> checkpoint, exit 143; --resume), 0.1 s per step,
    # 45 s in all
    jid = d.submit(job_spec(450, name="fake:delay=0.1", backend="slurm", threads=1, walltime=60))
    st = States(d, jid)
    events = []
    th = sse_progress(d, jid, events, timeout=420)
    j = wait(d, jid, ["completed", "failed", "cancelled"], 420)
    st.done()
    th.join(10)
    print("walltime: states", st.text())
    seq = [e["state"] for t, e in events if t == "state"]
    print("walltime: state events", " ".join(seq))
    check(j["state"] == "completed", "state %s: %s" % (j["state"], j["error"]))
    # the stream goes on through interrupted (requeued) to the end
    check("interrupted" in seq and seq[-1] == "completed", "state events: %s" % seq)
    i = seq.index("interrupted")
    check(seq[i + 1] == "queued" and "running" in seq[i + 1:], "resubmitted: %s" % seq)
    check(j["attempt"] >= 2, "attempts: %d" % j["attempt"])
    log = d.daemon_log()
    check("time limit reached" in log, "daemon log:\n%s" % log)
    print("walltime: %d runs (Slurm jobs), completed" % j["attempt"])
    return 0


def t_kill9(d, c):
    jid = d.submit(job_spec(20000, backend="slurm", threads=1))  # still running after the kill
    st = States(d, jid)
    j = d.wait_step(jid, 1, timeout=90)
    sid, step0 = j["scheduler_id"], j["progress"]["step"]
    d.p.send_signal(signal.SIGKILL)
    d.p.wait()
    d.p = None
    t_kill = time.time()
    out = c.run("squeue", "-h", "-o", "%i %T", "-j", str(sid))
    check("RUNNING" in out, "the Slurm job must go on without the daemon: %s" % out)
    d.start()
    j = wait(d, jid, ["completed", "failed", "cancelled"], 120)
    st.done()
    print("kill9: states", st.text())
    check(j["state"] == "completed", "state %s: %s" % (j["state"], j["error"]))
    check(j["scheduler_id"] == sid and j["attempt"] == 1, "re-attached to the same job: %s" % j)
    check("re-attached to slurm:%d" % sid in d.daemon_log(), "log:\n%s" % d.daemon_log())
    later = [s for s in st.steps if s > step0]
    check(later and later[-1] == 20000, "progress after the restart: %s" % st.steps)
    print("kill9: killed at step %d; completed %.1f s later, progress went on to %d" % (
        step0, time.time() - t_kill, later[-1]))
    return 0


def ranks2(d, backend):
    tmp = tempfile.mkdtemp(prefix="spflow-probe-")
    try:
        refuses = engine_refuses_ranks(tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    jid = d.submit(job_spec(600, backend=backend, ranks=2, threads=1))
    j = wait(d, jid, ["completed", "failed", "cancelled"], 120)
    print("%s ranks 2: %s %s" % (backend, j["state"], j["error"] or ""))
    if refuses:
        # the launcher ran the engine on 2 ranks, and it said so
        check(j["state"] == "failed" and "not implemented" in (j["error"] or ""),
              "expected the engine's refusal of 2 ranks: %s" % j)
        print("SKIP: the engine refuses more than one rank (issue 10); the %s launch path "
              "reached it on 2 ranks" % backend)
        return SKIP
    check(j["state"] == "completed", "2 ranks: %s %s" % (j["state"], j["error"]))
    return 0


def t_ranks2(d, c):
    return ranks2(d, "slurm")


def t_local_ranks2(d, c):
    return ranks2(d, "local")


def t_local_resources(d, c):
    def errs(s):
        r = d.req("POST", "/api/v1/jobs?dry_run=1", s)
        check(r.status == 422, "expected 422: %d %s" % (r.status, r.body[:300]))
        return {e["pointer"]: e for e in r.json()["errors"]}
    e = errs(job_spec(10, ranks=17))
    check("/resources/ranks" in e and "min(nx, ny) = 16" in e["/resources/ranks"]["detail"], e)
    e = errs(job_spec(10, backend="slurm"))
    check("/resources/backend" in e and "not enabled" in e["/resources/backend"]["detail"], e)
    s = job_spec(10, ranks=1)
    s["mesh"]["n"] = [256, 256, 256]
    e = errs(s)
    check("/resources/ranks" in e and "per rank" in e["/resources/ranks"]["detail"], e)
    e = errs(job_spec(10, partition="x;rm"))
    check("/resources/partition" in e, e)
    r = d.req("POST", "/api/v1/jobs?dry_run=1", job_spec(10, threads=1))
    check(r.status == 200 and r.json()["spec"]["resources"]["backend"] == "local", r.body[:300])
    jid = d.submit(job_spec(200, threads=1))
    j = wait(d, jid, ["completed", "failed"], 60)
    check(j["state"] == "completed" and j["backend"] == "local" and j["scheduler_id"] is None, j)
    err = open(os.path.join(d.data, "jobs", jid, "stderr.txt")).read()
    check("1 thread (--threads)" in err, "threads: %s" % err)
    # a resume may change the resources
    r = d.req("POST", "/api/v1/jobs/%s/resume" % jid, {"steps": 300, "resources": {"threads": 2}})
    check(r.status == 201, "resume with resources: %d %s" % (r.status, r.body[:300]))
    j = wait(d, jid, ["completed", "failed"], 60)
    check(j["state"] == "completed", j)
    err = open(os.path.join(d.data, "jobs", jid, "stderr.txt")).read()
    check("2 threads (--threads)" in err, "threads after resume: %s" % err)
    return 0


TESTS = {
    "submit": (t_submit, True),
    "cancel": (t_cancel, True),
    "walltime": (t_walltime, True),
    "kill9": (t_kill9, True),
    "ranks2": (t_ranks2, True),
    "local_ranks2": (t_local_ranks2, False),
    "local_resources": (t_local_resources, False),
}


def main():
    name = sys.argv[1]
    fn, slurm = TESTS[name]
    if not SPFLOW:
        print("SPFLOW is not set")
        return 2
    args = ["--backend", "local"]
    if name == "walltime":
        args += ["--slurm-grace", "59", "--max-attempts", "6"]
    if name == "local_resources":
        args += ["--max-rank-memory", "1G"]
    ok = False
    t0 = time.time()
    c = None
    d = None
    try:
        if slurm:
            c = cluster.Cluster()  # exits 77 without Slurm or root
            c.start()
            args += ["--backend", "slurm", "--slurm-poll", "0.5"]
        env = dict(c.env) if c else dict(os.environ)
        env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
                   OMP_NUM_THREADS="1")
        d = Daemon(args=args, engine=os.environ["FAKE_ENGINE"] if name == "walltime" else "",
                   env=env)
        d.start()
        rc = fn(d, c)
        d.stop()
        ok = True
        print("%s %s (%.1fs)" % ("SKIP" if rc == SKIP else "ok  ", name, time.time() - t0))
        return rc
    except Fail as e:
        print("FAIL %s: %s" % (name, e), file=sys.stderr)
        return 1
    finally:
        if d:
            d.cleanup(ok)
        if c:
            c.stop()
            if ok:
                shutil.rmtree(c.dir, ignore_errors=True)
            else:
                c.dump()
                print("slurm fixture kept: " + c.dir, file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
