#!/usr/bin/env python3
"""GET /jobs/{id}/archive, `spflow fetch --all`, and step 0 in `snapshots`.

    archive    the whole manifest as one tar (read by Python's tarfile as a
               stream): members <id>/<name>, contents equal to the manifest's
               sha256 and size; ?names= selects, an unknown name is a 404
    fetch_all  `spflow fetch ID --all` unpacks every file and checks it; a file
               changed after the manifest was made is refused (exit 1, no file)
    snapshots  GET /jobs/{id} lists step 0, the initial state, first

Environment: SPFLOWD, SPFLOW, FAKE_ENGINE, MKH5 (tests/api/CMakeLists.txt).
"""
import hashlib
import io
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "server"))
import test_server as ts  # noqa: E402

check = ts.check


def finished_job(d):
    jid = d.submit(ts.spec(steps=10))
    j = d.wait(jid, ["completed", "failed"])
    check(j["state"] == "completed", "job: %s" % j)
    return jid, d.req("GET", "/api/v1/jobs/%s/files" % jid).json()["items"]


def t_archive(d, tmp):
    jid, files = finished_job(d)
    r = d.req("GET", "/api/v1/jobs/%s/archive" % jid)
    check(r.status == 200 and r.header("Content-Type") == "application/x-tar", "archive %d" % r.status)
    check(r.header("Content-Disposition") == 'attachment; filename="%s.tar"' % jid, "disposition")
    check(len(r.body) % 512 == 0, "tar length %d is not a multiple of 512" % len(r.body))
    got = {}
    with tarfile.open(fileobj=io.BytesIO(r.body), mode="r|") as t:
        for m in t:
            check(m.isfile() and m.name.startswith(jid + "/"), "member %s" % m.name)
            got[m.name[len(jid) + 1:]] = t.extractfile(m).read()
    want = {f["name"]: f for f in files}
    check(sorted(got) == sorted(want), "members %s, manifest %s" % (sorted(got), sorted(want)))
    for name, data in got.items():
        check(len(data) == want[name]["size"] and
              hashlib.sha256(data).hexdigest() == want[name]["sha256"], "content of " + name)
    check(any("/" in n for n in got), "nested names (vtk/) are kept")
    r = d.req("GET", "/api/v1/jobs/%s/archive?names=summary.json,vtk/fields_00000005.vti" % jid)
    with tarfile.open(fileobj=io.BytesIO(r.body), mode="r|") as t:
        names = [m.name for m in t]
    check(names == [jid + "/summary.json", jid + "/vtk/fields_00000005.vti"] or
          sorted(names) == sorted([jid + "/summary.json", jid + "/vtk/fields_00000005.vti"]),
          "chosen members %s" % names)
    r = d.req("GET", "/api/v1/jobs/%s/archive?names=summary.json,nope.bin" % jid)
    check(r.status == 404 and "nope.bin" in r.json()["detail"], "unknown name: %d %s" % (r.status, r.body))
    check(d.req("GET", "/api/v1/jobs/%s/archive" % ("0" * 26)).status == 404, "unknown job")


def t_fetch_all(d, tmp):
    jid, files = finished_job(d)
    env = dict(os.environ, SPFLOW_DATA=d.data)
    env.pop("SPFLOW_URL", None)
    env.pop("SPFLOW_TOKEN", None)
    out = os.path.join(tmp, "all")
    p = subprocess.run([ts.SPFLOW, "fetch", jid[:-2], "--all", "-o", out], capture_output=True,
                       env=env, timeout=60)
    check(p.returncode == 0, "fetch --all: %d %s" % (p.returncode, p.stderr))
    for f in files:
        path = os.path.join(out, f["name"])
        check(os.path.exists(path) and
              hashlib.sha256(open(path, "rb").read()).hexdigest() == f["sha256"], "file " + f["name"])
    check(not [n for n in os.listdir(out) if n.endswith(".part")], "no .part left")
    check(("%d of %d files" % (len(files), len(files))).encode() in p.stderr, p.stderr)
    # a file that changed after the manifest: refused
    with open(os.path.join(d.data, "jobs", jid, "log.txt"), "a") as f:
        f.write("changed\n")
    out2 = os.path.join(tmp, "changed")
    p = subprocess.run([ts.SPFLOW, "fetch", jid, "--all", "-o", out2], capture_output=True,
                       env=env, timeout=60)
    check(p.returncode == 1 and b"log.txt: sha256 mismatch" in p.stderr, "changed file: %d %s" %
          (p.returncode, p.stderr))
    check(not os.path.exists(os.path.join(out2, "log.txt")) and
          os.path.exists(os.path.join(out2, "summary.json")), "only the changed file is refused")


def t_snapshots(d, tmp):
    jid, _ = finished_job(d)
    j = d.job(jid)
    check(j["snapshots"] == [0, 5, 10], "snapshots %s" % j["snapshots"])


if __name__ == "__main__":
    name = sys.argv[1]
    fn = {"archive": t_archive, "fetch_all": t_fetch_all, "snapshots": t_snapshots}[name]
    d = ts.Daemon()
    tmp = tempfile.mkdtemp(prefix="spflow-arc-")
    ok = False
    try:
        d.start()
        fn(d, tmp)
        ok = True
        print("ok " + name)
    except ts.Fail as e:
        print("FAIL %s: %s" % (name, e), file=sys.stderr)
    finally:
        d.cleanup(ok)
        shutil.rmtree(tmp, ignore_errors=True)
    sys.exit(0 if ok else 1)
