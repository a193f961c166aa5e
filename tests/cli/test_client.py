#!/usr/bin/env python3
"""spflow's client commands against a real spflowd (with the fake engine of
tests/server): what a new user meets.

    datadir   spflowd, the client and scripts/demo share one default data
              directory ($SPFLOW_DATA, else ~/spflow-data): a daemon started
              without --data and a client given nothing find each other; with no
              token the client says where it looked
    prefix    job ids abbreviated to any unique prefix (status, watch, fetch);
              ambiguous and unknown prefixes are named
    watchbar  on a terminal `spflow watch` draws `spflow run`'s progress bar

Environment: SPFLOWD, SPFLOW, FAKE_ENGINE (set by tests/cli/CMakeLists.txt).
"""
import os
import pty
import re
import select
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "server"))
import test_server as ts  # noqa: E402  (Daemon, spec, check)

SPFLOW = os.environ["SPFLOW"]
SPFLOWD = os.environ["SPFLOWD"]
FAKE = os.environ["FAKE_ENGINE"]
check = ts.check


def clean_env(**kw):
    env = {k: v for k, v in os.environ.items()
           if k not in ("SPFLOW_DATA", "SPFLOW_URL", "SPFLOW_TOKEN")}
    env.update(kw)
    return env


def spflow(args, env, timeout=30):
    return subprocess.run([SPFLOW] + args, capture_output=True, env=env, timeout=timeout)


def t_datadir(tmp):
    home = os.path.join(tmp, "home")
    os.makedirs(home)
    env = clean_env(HOME=home)
    # no daemon yet: the message names the file it looked for
    p = spflow(["status"], env)
    want = os.path.join(home, "spflow-data", "token")
    check(p.returncode == 2 and want.encode() in p.stderr and b"SPFLOW_TOKEN" in p.stderr,
          "no-token message: %r" % p.stderr)
    p = spflow(["status"], clean_env(HOME=home, SPFLOW_DATA=os.path.join(tmp, "elsewhere")))
    check(b"elsewhere/token" in p.stderr and b"$SPFLOW_DATA" in p.stderr,
          "no-token message names $SPFLOW_DATA: %r" % p.stderr)
    # the daemon without --data, on a free port, uses the same directory
    d = subprocess.Popen([SPFLOWD, "--listen", "127.0.0.1:0", "--engine", FAKE],
                         stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env)
    try:
        line = d.stdout.readline().decode()
        check(line.startswith("listening on"), "daemon: %r" % line)
        check(os.path.exists(want), "the daemon's token is in ~/spflow-data")
        jf = os.path.join(tmp, "job.json")
        open(jf, "w").write(ts.json.dumps(ts.spec(steps=5)))
        p = spflow(["submit", jf, "--wait"], env)
        check(p.returncode == 0, "submit --wait with no options: %d %r" % (p.returncode, p.stderr))
        jid = p.stdout.decode().split()[0]
        p = spflow(["status", jid], env)
        check(p.returncode == 0 and b"completed" in p.stdout, "status: %r" % p.stdout)
    finally:
        d.terminate()
        d.wait(30)


def t_prefix(tmp):
    d = ts.Daemon().start()
    ok = False
    try:
        env = clean_env(SPFLOW_DATA=d.data)
        a = d.submit(ts.spec(steps=3))
        b = d.submit(ts.spec(steps=3))
        d.wait(a, ["completed"])
        d.wait(b, ["completed"])
        common = os.path.commonprefix([a, b])
        check(len(common) < 25, "two ids share %r" % common)
        for jid in (a, b):
            short = jid[:len(common) + 1]
            p = spflow(["status", short.lower()], env)
            check(p.returncode == 0 and p.stdout.decode().startswith(jid),
                  "status %s: %r %r" % (short, p.stdout, p.stderr))
        p = spflow(["watch", a[:len(common) + 1]], env)
        check(p.returncode == 0 and b"completed" in p.stdout, "watch by prefix: %r" % p.stderr)
        out = os.path.join(tmp, "f")
        p = spflow(["fetch", b[:len(common) + 1], "summary.json", "-o", out], env)
        check(p.returncode == 0 and os.listdir(out) == ["summary.json"], "fetch by prefix %r" %
              p.stderr)
        if common:
            p = spflow(["status", common], env)
            check(p.returncode == 1 and b"ambiguous" in p.stderr and a.encode() in p.stderr and
                  b.encode() in p.stderr, "ambiguous prefix: %r" % p.stderr)
        p = spflow(["status", "ZZZZZZ"], env)
        check(p.returncode == 1 and b"no job id starts with 'ZZZZZZ'" in p.stderr,
              "unknown prefix: %r" % p.stderr)
        ok = True
    finally:
        d.cleanup(ok)


def t_watchbar(tmp):
    d = ts.Daemon().start()
    ok = False
    try:
        env = clean_env(SPFLOW_DATA=d.data)
        jid = d.submit(ts.spec(name="fake:delay=0.05", steps=40))
        # stderr on a terminal: the bar; stdout a pipe: the state lines
        master, slave = pty.openpty()
        p = subprocess.Popen([SPFLOW, "watch", jid], stdout=subprocess.PIPE, stderr=slave, env=env)
        os.close(slave)
        term = b""
        end = time.time() + 60
        while time.time() < end:
            r, _, _ = select.select([master], [], [], 0.5)
            if r:
                try:
                    chunk = os.read(master, 4096)
                except OSError:
                    break
                if not chunk:
                    break
                term += chunk
            elif p.poll() is not None:
                break
        out = p.communicate(timeout=30)[0]
        os.close(master)
        check(p.returncode == 0 and b"state: completed" in out, "watch: %r" % out)
        bars = re.findall(rb"\r\[([#.]{30})\] +([0-9.]+)%  step (\d+)/40  [0-9.]+ steps/s  ETA ",
                          term)
        check(len(bars) >= 2, "no progress bar on the terminal: %r" % term[-400:])
        check(bars[-1][2] == b"40" and bars[-1][0] == b"#" * 30, "last bar %r" % (bars[-1],))
        check(b"step 40/40  t=" not in out, "line format printed on a terminal")
        ok = True
    finally:
        d.cleanup(ok)


TESTS = {"datadir": t_datadir, "prefix": t_prefix, "watchbar": t_watchbar}

if __name__ == "__main__":
    tmp = tempfile.mkdtemp(prefix="spflow-client-test-")
    try:
        TESTS[sys.argv[1]](tmp)
        print("ok " + sys.argv[1])
    except ts.Fail as e:
        print("FAIL %s: %s" % (sys.argv[1], e), file=sys.stderr)
        sys.exit(1)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
