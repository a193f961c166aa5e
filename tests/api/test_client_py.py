#!/usr/bin/env python3
"""python/spflow_client.py against the real daemon (spflowd).

    install   `pip install ./python` (a venv over the system packages, no
              network): the module imports from the venv as spflow-client
    workflow  with the fake engine: from_data_dir, dry run, an invalid spec
              (every error), submit, jobs(), job(prefix), wait(progress=True)
              draws the bar, events(), observables(), files(), fetch() with
              sha256 checks (a wrong digest is refused and leaves no file),
              cancel(), resume(steps)
    real      one small job through the real engine: observables are numbers
              and the fetched summary.json parses

Environment: SPFLOWD, SPFLOW, FAKE_ENGINE, MKH5 (tests/api/CMakeLists.txt).
"""
import contextlib
import io
import json
import os
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tests", "server"))
sys.path.insert(0, os.path.join(ROOT, "python"))
import test_server as ts  # noqa: E402
import spflow_client as sc  # noqa: E402

check = ts.check
SKIP = 77


def t_install(d, tmp):
    src = os.path.join(tmp, "src")
    shutil.copytree(os.path.join(ROOT, "python"), src)  # setuptools builds in the tree
    venv = os.path.join(tmp, "venv")
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", venv],
                   check=True)
    py = os.path.join(venv, "bin", "python")
    if subprocess.run([py, "-c", "import setuptools, wheel, pip"], capture_output=True).returncode:
        print("SKIP install: %s lacks pip, setuptools or wheel (scripts/deps installs them for "
              "/usr/bin/python3)" % sys.executable)
        return SKIP
    p = subprocess.run([py, "-m", "pip", "install", "--no-build-isolation", "--no-deps",
                        "--no-index", "--quiet", src], capture_output=True, text=True)
    check(p.returncode == 0, "pip install ./python: %s %s" % (p.stdout, p.stderr))
    p = subprocess.run([py, "-c", "import spflow_client, importlib.metadata as m; "
                        "print(spflow_client.__file__); print(m.version('spflow-client'))"],
                       capture_output=True, text=True, cwd=tmp)
    check(p.returncode == 0 and p.stdout.startswith(venv) and p.stdout.split()[1] == "0.1.0",
          "installed module: %s %s" % (p.stdout, p.stderr))


def t_workflow(d, tmp):
    c = sc.Client.from_data_dir(d.data)
    check(c.port == d.port and c.token == d.token, "from_data_dir reads port and token")
    try:
        sc.Client.from_data_dir(os.path.join(tmp, "nothing"))
        check(False, "from_data_dir without a token")
    except sc.SpflowError as e:
        check("nothing/token" in str(e), "names the token file: %s" % e)
    resolved = c.submit(ts.spec(steps=4), dry_run=True)
    check(resolved["steps"] == 4 and "derived" in resolved, "dry run returns the resolved spec")
    resolved = c.submit(ts.spec(steps=4), dry_run=True, resources={"threads": 1})
    check(resolved["resources"] == {"backend": "local", "ranks": 1, "threads": 1, "nodes": 1,
                                    "walltime": 0, "partition": ""},
          "resources= is echoed with the defaults: %s" % resolved.get("resources"))
    check([b["name"] for b in c.backends()] == ["local"], "backends(): %s" % c.backends())
    try:
        c.submit({"mode": "navier_stokes", "mesh": {"n": [7, 8, 8]}, "steps": 0})
        check(False, "invalid spec accepted")
    except sc.SpflowError as e:
        ptrs = {x["pointer"] for x in e.errors}
        check(e.status == 422 and "/mesh/n/0" in ptrs and "/mesh/n/0" in str(e),
              "422 errors: %s %s" % (e.status, ptrs))
    jf = os.path.join(tmp, "job.json")
    json.dump(ts.spec(name="fake:delay=0.03", steps=30), open(jf, "w"))
    job = c.submit(jf)
    check(len(job.id) == 26 and job.state in ("queued", "running"), "submit: %r" % job)
    other = c.submit(ts.spec(steps=3))
    check({job.id, other.id} <= {j.id for j in c.jobs()}, "jobs() lists both")
    check(c.job(job.id[:-1]).id == job.id, "job(prefix)")
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        state = job.wait(progress=True)
    check(state == "completed", "wait: %s" % state)
    check("\r[" + "#" * 30 + "] 100.0%  step 30/30" in err.getvalue(), "bar: %r" % err.getvalue()[-200:])
    evs = list(job.events())
    check(evs and evs[0]["event"] == "state" and evs[-1]["data"]["state"] == "completed",
          "events of a finished job: %s" % evs)
    obs = job.observables()
    check(isinstance(obs, dict) or hasattr(obs, "columns"), "observables type")
    steps = list(obs["step"])
    check(steps and steps[-1] == 30 and "kinetic_energy" in obs, "observables: %s" % list(obs)[:5])
    check(list(job.observables(names=["step"], since_step=20)["step"]) == [s for s in steps if s > 20],
          "names/since_step")
    files = {f["name"]: f for f in job.files()}
    check("summary.json" in files and "result.h5" in files, "files: %s" % list(files))
    got = job.fetch(["summary.json", "vtk/fields_00000005.vti"], os.path.join(tmp, "out"))
    check([os.path.relpath(p, os.path.join(tmp, "out")) for p in got] ==
          ["summary.json", os.path.join("vtk", "fields_00000005.vti")], "fetched %s" % got)
    check(os.path.getsize(got[0]) == files["summary.json"]["size"], "size")
    real_files = job.files
    job.files = lambda: [dict(f, sha256="0" * 64) if f["name"] == "log.txt" else f for f in real_files()]
    try:
        job.fetch("log.txt", os.path.join(tmp, "bad"))
        check(False, "a wrong sha256 was accepted")
    except sc.SpflowError as e:
        check("sha256" in str(e) and not os.path.exists(os.path.join(tmp, "bad", "log.txt")) and
              not os.path.exists(os.path.join(tmp, "bad", "log.txt.part")), "digest check: %s" % e)
    job.files = real_files
    try:
        job.fetch(["no-such-file"], tmp)
        check(False, "unknown name fetched")
    except sc.SpflowError as e:
        check("no-such-file" in str(e), str(e))
    job.resume(steps=40)
    check(job.state == "queued", "resume: %s" % job.info["state"])
    check(job.wait(progress=False) == "completed", "resumed job completes")
    check(job.info["attempt"] == 2, "attempt after resume: %s" % job.info["attempt"])
    check(job.observables()["step"][-1] == 40, "resumed to 40")
    long = c.submit(ts.spec(name="fake:delay=0.1", steps=500))
    d.wait_step(long.id, 1)
    check(long.cancel().state == "cancelling", "cancel a running job: %s" % long.state)
    check(long.wait(progress=False) == "cancelled", "cancelled")
    other.wait(progress=False)
    other.delete()
    check(other.id not in {j.id for j in c.jobs()}, "delete")


def t_real(d, tmp):
    c = sc.Client.from_data_dir(d.data)
    job = c.submit({"name": "py-real", "mode": "navier_stokes", "mesh": {"n": [16, 16, 16]},
                    "particles": {"radius": 3, "xi": 2, "species": [{"count": 1, "mass_ratio": 2}]},
                    "gravity": {"g": 0.01}, "steps": 10, "output": {"every": 5}})
    check(job.wait(progress=False) == "completed", "real job: %s\n%s" % (job.info.get("error"),
                                                                         job.log(tail=10)))
    check(job.info["snapshots"] == [0, 5, 10], "snapshots of a real run: %s" % job.info["snapshots"])
    obs = job.observables(names=["step", "kinetic_energy", "vp_y"])
    check(list(obs["step"])[-1] == 10 and all(isinstance(v, (int, float)) for v in obs["kinetic_energy"]) and
          obs["kinetic_energy"][-1] > 0,
          "observables %s" % obs)
    check(obs["vp_y"][-1] < 0, "the sphere settles (g along -y): vp_y %s" % obs["vp_y"][-1])
    (path,) = job.fetch("summary.json", tmp)
    check("final" in json.load(open(path)) or json.load(open(path)), "summary.json parses")


if __name__ == "__main__":
    name = sys.argv[1]
    fn = {"install": t_install, "workflow": t_workflow, "real": t_real}[name]
    d = ts.Daemon(engine=os.environ["SPFLOW"] if name == "real" else None)
    tmp = tempfile.mkdtemp(prefix="spflow-py-")
    ok = False
    try:
        d.start()
        if fn(d, tmp) == SKIP:
            sys.exit(SKIP)
        ok = True
        print("ok " + name)
    except (ts.Fail, sc.SpflowError) as e:
        print("FAIL %s: %s" % (name, e), file=sys.stderr)
    finally:
        d.cleanup(ok)
        shutil.rmtree(tmp, ignore_errors=True)
    sys.exit(0 if ok else 1)
