#!/usr/bin/env python3
"""spflowd under hostile and heavy use (issue 13): the cases that broke it,
each as a test of its own.  Same driver and conventions as test_server.py
(whose Daemon and helpers these use):

    test_hostile.py NAME      run one test (ctest: server.NAME)
"""
import json
import os
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import test_server as ts  # noqa: E402
from test_server import check, spec, SKIP  # noqa: E402


def mount_tmpfs(size):
    """A fresh tmpfs of `size`; None (the test skips) where mounting is not
    permitted (not root, no CAP_SYS_ADMIN, a container without it)."""
    mnt = tempfile.mkdtemp(prefix="spflowd-tmpfs-")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=%s,mode=0700" % size, "tmpfs", mnt],
                       capture_output=True)
    if r.returncode != 0:
        print("SKIP: cannot mount a tmpfs here (%s); the disk-full case needs one" %
              r.stderr.decode().strip())
        os.rmdir(mnt)
        return None
    return mnt


def t_disk_full(d):
    """item 2: the disk fills during a run.  The job's end is still recorded
    (failed, with the engine's ENOSPC message), cancel then answers 200 and
    changes nothing, and after a restart the job stays failed (it does not
    run again).  The data directory is on a small tmpfs of its own."""
    d.stop()
    mnt = mount_tmpfs("24m")
    if not mnt:
        return SKIP
    try:
        dd = ts.Daemon(data=os.path.join(mnt, "data"), args=["--min-free", "0", "--disk-quota",
                                                                "0"])
        os.makedirs(dd.data, mode=0o700)
        dd.start()
        try:
            jid = dd.submit(spec(name="fake:delay=0.01;grow=1000000", steps=100000))
            j = dd.wait(jid, ["failed", "completed", "cancelled"], timeout=60)
            check(j["state"] == "failed" and "No space left" in (j["error"] or ""),
                  "disk full -> failed with ENOSPC: %s %s" % (j["state"], j["error"]))
            r = dd.req("POST", "/api/v1/jobs/%s/cancel" % jid)
            check(r.status == 200 and r.json()["state"] == "failed", "cancel after the end: %d %s"
                  % (r.status, r.body[:200]))
            # free the space the run took, restart: the record is on disk
            os.unlink(os.path.join(dd.data, "jobs", jid, "big.bin"))
            dd.stop()
            dd.start()
            time.sleep(1)
            j = dd.job(jid)
            check(j["state"] == "failed" and j["attempt"] == 1, "after restart: %s attempt %d" % (
                j["state"], j["attempt"]))
        finally:
            dd.cleanup(True)
    finally:
        subprocess.run(["umount", "-l", mnt])
        os.rmdir(mnt)


def jobdir(d, jid):
    return os.path.join(d.data, "jobs", jid)


def t_observables_dup(d):
    """item 3: duplicate column names -- asked for 1500 times, and repeated
    511 times in the CSV header -- select one column once (the old daemon
    overran a 512-entry stack array and crashed)."""
    jid = d.submit(spec(steps=5))
    d.wait(jid, ["completed"])
    cols = ["step", "time"] + ["a"] * 511
    rows = [",".join(cols)] + [",".join([str(k), str(0.1 * k)] + [str(k * 10)] * 511)
                               for k in range(1, 4)]
    open(os.path.join(jobdir(d, jid), "observables.csv"), "w").write("\n".join(rows) + "\n")
    base = "/api/v1/jobs/%s/observables" % jid
    r = d.req("GET", base + "?names=" + ",".join(["a"] * 1500))
    check(r.status == 200, "duplicate names: %d" % r.status)
    o = r.json()
    check(o["names"] == ["a"] and o["columns"]["a"] == [10, 20, 30], "one column a: %s" % o["names"])
    r = d.req("GET", base + "?names=step,a,step,a,time")
    check(r.json()["names"] == ["step", "a", "time"], "order of first mention, once each")
    r = d.req("GET", base)
    check(r.json()["names"] == ["step", "time", "a"], "header duplicates once: %s" % r.json()["names"])
    r = d.req("GET", base + "?names=" + ",".join(["a"] * 1500), headers={"Accept": "text/csv"})
    check(r.status == 200 and r.body.decode().splitlines()[0] == "a", "CSV: one column")
    check(d.req("GET", "/api/v1/health", token=False).status == 200, "daemon alive")


def t_observables_symlink(d):
    """item 7: observables.csv and log.txt replaced by symlinks to a file
    outside the job directory are not followed."""
    jid = d.submit(spec(steps=5))
    d.wait(jid, ["completed"])
    secret = os.path.join(d.data, "secret.csv")
    open(secret, "w").write("step,secret_col\n1,42\n")
    for name in ("observables.csv", "log.txt", "stderr.txt"):
        p = os.path.join(jobdir(d, jid), name)
        if os.path.exists(p):
            os.unlink(p)
        os.symlink(secret, p)
    r = d.req("GET", "/api/v1/jobs/%s/observables" % jid)
    check(r.status == 200 and b"secret" not in r.body and r.json()["names"] == [],
          "observables symlink followed: %s" % r.body[:200])
    r = d.req("GET", "/api/v1/jobs/%s/observables" % jid, headers={"Accept": "text/csv"})
    check(b"secret" not in r.body, "CSV symlink followed")
    r = d.req("GET", "/api/v1/jobs/%s/log" % jid)
    check(r.status == 200 and b"secret" not in r.body, "log symlink followed: %s" % r.body[:200])


def t_quota_hard(d):
    """item 6: --disk-quota 4M is a limit, not a poll: a run writing 2 MB per
    step fails with "disk quota exceeded" and its directory stays within the
    quota (the old daemon overshot to 20 MB and failed with ENOSPC)."""
    jid = d.submit(spec(name="fake:delay=0.001;grow=2000000", steps=1000))
    j = d.wait(jid, ["failed", "completed"], timeout=60)
    check(j["state"] == "failed" and (j["error"] or "").startswith("disk quota exceeded"),
          "quota: %s %s" % (j["state"], j["error"]))
    used = sum(os.path.getsize(os.path.join(dp, f)) for dp, _, fs in os.walk(jobdir(d, jid))
               for f in fs)
    check(used <= 4 * 1024 * 1024 + 65536, "job directory %d bytes > quota 4 MiB" % used)
    check(d.req("GET", "/api/v1/info").json()["limits"]["disk_quota_bytes"] == 4 << 20, "info")


def t_malformed_json(d):
    """item 9: malformed JSON is 400 whichever parser notices it -- cJSON
    (syntax) or the engine's strict scanner (leading zeros, raw control
    characters in strings, invalid UTF-8) -- and never 422."""
    good = json.dumps(spec()).encode()
    bodies = [b"{", b"[1,2]", b"{\"a\":1} x", good.replace(b'"steps": 20', b'"steps": 020'),
              good.replace(b'"fake:', b'"\tfake:'), good.replace(b'"fake:', b'"\xff\xfefake:'),
              good.replace(b'"fake:', b'"\xed\xa0\x80fake:'), good + b"\x00"]
    for b in bodies:
        for path in ("/api/v1/jobs", "/api/v1/jobs?dry_run=1"):
            r = d.req("POST", path, b)
            check(r.status == 400 and r.json()["error"]["code"] == "bad-request",
                  "%r -> %d %s" % (b[:40], r.status, r.body[:200]))
    check(d.req("POST", "/api/v1/jobs?dry_run=1", good).status == 200, "valid is 200")
    bad = json.dumps(dict(spec(), steps=-1))
    check(d.req("POST", "/api/v1/jobs?dry_run=1", bad).status == 422, "invalid spec stays 422")


def t_steps_limit(d):
    """item 10: --max-steps is a limit like the grid and particle ones, on
    submit and on resume."""
    r = d.req("POST", "/api/v1/jobs?dry_run=1", spec(steps=1001))
    check(r.status == 422 and r.json()["errors"][0]["pointer"] == "/steps", "steps: %d %s" % (
        r.status, r.body[:200]))
    jid = d.submit(spec(steps=10))
    d.wait(jid, ["completed"])
    r = d.req("POST", "/api/v1/jobs/%s/resume" % jid, {"steps": 5000})
    check(r.status == 422 and b"/steps" in r.body, "resume past the limit: %d" % r.status)
    check(d.req("GET", "/api/v1/info").json()["limits"]["max_steps"] == 1000, "info")


def t_no_paths(d):
    """item 10: an engine failure names no absolute path of the daemon: the
    engine runs in its job directory with relative arguments, and what it
    says about absolute ones is rewritten to DATA/..."""
    eng = os.path.join(d.data, "engine.sh")
    open(eng, "w").write("#!/bin/sh\necho \"args: $*\" >&2\n"
                         "echo \"cannot write $(pwd)/result.h5\" >&2\nexit 1\n")
    os.chmod(eng, 0o755)
    d.stop()
    d.engine = eng
    d.start()
    jid = d.submit(spec(steps=5))
    j = d.wait(jid, ["failed"])
    err = j["error"] or ""
    check(d.data not in err and os.path.realpath(d.data) not in err and "DATA/jobs/" in err,
          "error: %s" % err)
    log = d.req("GET", "/api/v1/jobs/%s/log" % jid).body.decode()
    check("args: run job.json --out . --progress ndjson:@progress.ndjson" in log, "relative arguments: %s" % log)
    for path in ("/api/v1/jobs/%s/files/nothing" % jid, "/api/v1/jobs/%s/slice" % jid,
                 "/api/v1/jobs/%s/particles" % jid):
        b = d.req("GET", path).body.decode()
        check(d.data not in b and os.path.realpath(d.data) not in b, "%s: %s" % (path, b))


def t_etag(d):
    """item 10: the ETag and the manifest's sha256 describe the bytes served,
    also after the engine replaced a published file (a new checkpoint)."""
    import hashlib
    jid = d.submit(spec(steps=10))
    d.wait(jid, ["completed"])
    base = "/api/v1/jobs/%s/files/" % jid
    r = d.req("GET", base + "checkpoint.h5")
    check(r.status == 200 and r.header("ETag") == '"%s"' % hashlib.sha256(r.body).hexdigest(),
          "ETag of the served bytes")
    p = os.path.join(jobdir(d, jid), "checkpoint.h5")
    new = b"a newer checkpoint" * 100
    open(p + ".new", "wb").write(new)
    os.rename(p + ".new", p)
    r = d.req("GET", base + "checkpoint.h5")
    check(r.body == new and r.header("ETag") == '"%s"' % hashlib.sha256(new).hexdigest(),
          "ETag after the replace: %s" % r.header("ETag"))
    r = d.req("GET", base + "checkpoint.h5", headers={"Range": "bytes=0-9"})
    check(r.status == 206 and r.body == new[:10] and r.header("Content-Range") ==
          "bytes 0-9/%d" % len(new), "Range on the new version")
    items = {f["name"]: f for f in d.req("GET", "/api/v1/jobs/%s/files" % jid).json()["items"]}
    check(items["checkpoint.h5"]["sha256"] == hashlib.sha256(new).hexdigest() and
          items["checkpoint.h5"]["size"] == len(new), "manifest updated")


def t_data_dir(d):
    """item 10: a pre-existing data directory that others can read (0755,
    jobs.db 0644) is tightened to 0700/0600 with a log line; one owned by
    another user is refused with a message."""
    d.stop()
    os.chmod(d.data, 0o755)
    os.chmod(os.path.join(d.data, "jobs.db"), 0o644)
    d.start()
    check(os.stat(d.data).st_mode & 0o777 == 0o700, "DATA tightened")
    check(os.stat(os.path.join(d.data, "jobs.db")).st_mode & 0o777 == 0o600, "jobs.db tightened")
    check("tightened to 0700" in d.daemon_log(), "logged")
    jid = d.submit(spec(steps=3))
    d.wait(jid, ["completed"])
    for dp, dn, fs in os.walk(d.data):
        for f in [x for x in fs + dn if x != "daemon.log"]:
            m = os.lstat(os.path.join(dp, f)).st_mode
            check(m & 0o077 == 0, "%s is mode %o" % (os.path.join(dp, f), m & 0o777))
    if os.geteuid() == 0:
        other = tempfile.mkdtemp(prefix="spflowd-other-")
        os.chown(other, 65534, 65534)
        p = subprocess.run([ts.SPFLOWD, "--listen", "127.0.0.1:0", "--data", other],
                           capture_output=True, timeout=20)
        check(p.returncode != 0 and b"belongs to another user" in p.stderr,
              "foreign data dir refused: %d %s" % (p.returncode, p.stderr[-300:]))
        os.rmdir(other)


HOSTILE = {
    "disk_full": (t_disk_full, []),
    "observables_dup": (t_observables_dup, []),
    "observables_symlink": (t_observables_symlink, []),
    "quota_hard": (t_quota_hard, ["--disk-quota", "4M", "--quota-check", "2"]),
    "malformed_json": (t_malformed_json, []),
    "steps_limit": (t_steps_limit, ["--max-steps", "1000"]),
    "no_paths": (t_no_paths, []),
    "etag": (t_etag, []),
    "data_dir": (t_data_dir, []),
}

if __name__ == "__main__":
    ts.TESTS.update(HOSTILE)
    sys.exit(ts.main())
