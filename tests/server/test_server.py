#!/usr/bin/env python3
"""spflowd tests: each starts the daemon on 127.0.0.1 port 0 with a fresh
data directory, reads the bound port from its first stdout line, and talks
to it over HTTP (http.client, no third-party modules).

    test_server.py NAME      run one test (ctest runs each as its own entry)
    test_server.py           run all

Environment (set by tests/server/CMakeLists.txt): SPFLOWD, SPFLOW (the
real engine), FAKE_ENGINE, MKH5.  Exit 0 pass, 1 fail, 77 skipped.
"""
import hashlib
import http.client
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

SPFLOWD = os.environ.get("SPFLOWD", "spflowd")
SPFLOW = os.environ.get("SPFLOW", "spflow")
FAKE = os.environ.get("FAKE_ENGINE", os.path.join(os.path.dirname(__file__), "fake_engine.py"))
MKH5 = os.environ.get("MKH5", "")
SKIP = 77


class Fail(Exception):
    pass


def check(cond, msg):
    if not cond:
        raise Fail(msg)


def spec(name="fake:delay=0.02", steps=20, **extra):
    s = {"name": name, "mode": "navier_stokes", "mesh": {"n": [8, 8, 8]}, "steps": steps,
         "output": {"every": 5, "checkpoint_every": 5, "formats": ["hdf5", "vtk"]}}
    s.update(extra)
    return s


class Resp:
    def __init__(self, status, headers, body):
        self.status = status
        self.headers = headers
        self.body = body

    def header(self, name):
        for k, v in self.headers:
            if k.lower() == name.lower():
                return v
        return None

    def json(self):
        return json.loads(self.body.decode())


class Daemon:
    def __init__(self, data=None, args=(), engine=None, env=None):
        self.data = data or tempfile.mkdtemp(prefix="spflowd-test-")
        self.args = list(args)
        self.engine = engine if engine is not None else FAKE
        self.env = dict(os.environ)
        if MKH5:
            self.env["SPFLOW_TEST_MKH5"] = MKH5
        if env:
            self.env.update(env)
        self.p = None

    def start(self):
        cmd = [SPFLOWD, "--listen", "127.0.0.1:0", "--data", self.data, "--cancel-grace", "3",
               "--heartbeat", "1", "--quota-check", "0.2"]
        if self.engine:
            cmd += ["--engine", self.engine]
        cmd += self.args
        self.logf = open(os.path.join(self.data, "daemon.log"), "ab")
        self.p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=self.logf, env=self.env)
        line = self.p.stdout.readline().decode()
        check(line.startswith("listening on http://127.0.0.1:"), "first line: %r" % line)
        self.port = int(line.strip().rsplit(":", 1)[1])
        check(int(open(os.path.join(self.data, "port")).read()) == self.port, "DATA/port")
        self.token = open(os.path.join(self.data, "token")).read().strip()
        return self

    def conn(self, timeout=30):
        return http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout)

    def req(self, method, path, body=None, headers=None, token=True, ctype="application/json"):
        h = {}
        if token is True:
            h["Authorization"] = "Bearer " + self.token
        elif token:
            h["Authorization"] = "Bearer " + token
        if body is not None and not isinstance(body, (bytes, str)):
            body = json.dumps(body)
        if isinstance(body, str):
            body = body.encode()
        if body is not None and ctype:
            h["Content-Type"] = ctype
        if headers:
            h.update(headers)
        for attempt in range(5):
            c = self.conn()
            try:
                c.request(method, path, body=body, headers=h)
                r = c.getresponse()
                data = r.read()
                return Resp(r.status, r.getheaders(), data)
            except (ConnectionResetError, BrokenPipeError, http.client.RemoteDisconnected):
                if attempt == 4:
                    raise
                time.sleep(0.1)
            finally:
                c.close()

    def submit(self, s, query="", **kw):
        r = self.req("POST", "/api/v1/jobs" + query, s, **kw)
        check(r.status == 201, "submit: %d %s" % (r.status, r.body[:500]))
        check(r.header("Location") == "/api/v1/jobs/" + r.json()["id"], "Location")
        return r.json()["id"]

    def job(self, jid):
        r = self.req("GET", "/api/v1/jobs/" + jid)
        check(r.status == 200, "get job: %d" % r.status)
        return r.json()

    def wait(self, jid, states, timeout=30):
        end = time.time() + timeout
        j = None
        while time.time() < end:
            j = self.job(jid)
            if j["state"] in states:
                return j
            time.sleep(0.05)
        raise Fail("job %s stayed %s (wanted %s); log:\n%s" % (
            jid, j and j["state"], states, self.daemon_log()))

    def wait_step(self, jid, step, timeout=30):
        end = time.time() + timeout
        while time.time() < end:
            j = self.job(jid)
            p = j.get("progress") or {}
            if p.get("step", -1) >= step and j["state"] == "running":
                return j
            check(j["state"] in ("queued", "running"), "job ended early: %s" % j)
            time.sleep(0.05)
        raise Fail("job %s did not reach step %d" % (jid, step))

    def daemon_log(self):
        try:
            return open(os.path.join(self.data, "daemon.log")).read()[-4000:]
        except OSError:
            return ""

    def stop(self, sig=signal.SIGTERM, timeout=30):
        if self.p and self.p.poll() is None:
            self.p.send_signal(sig)
            try:
                self.p.wait(timeout)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()
                raise Fail("daemon did not stop within %ds" % timeout)
        rc = self.p.returncode if self.p else 0
        self.p = None
        return rc

    def sanitizer_report(self):
        """Sanitizer findings in the daemon's log (builds with SP_ASAN)."""
        try:
            text = open(os.path.join(self.data, "daemon.log"), errors="replace").read()
        except OSError:
            return None
        for marker in ("ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "runtime error:",
                       "WARNING: ThreadSanitizer"):
            if marker in text:
                return text[text.index(marker) - 200 if text.index(marker) > 200 else 0:][:3000]
        return None

    def cleanup(self, ok):
        try:
            self.stop()
        except Fail:
            pass
        if ok:
            shutil.rmtree(self.data, ignore_errors=True)
        else:
            print("data dir kept: " + self.data, file=sys.stderr)
            print(self.daemon_log(), file=sys.stderr)


def sse_events(d, path, headers=None, until=None, timeout=20, max_events=10000):
    """Read an SSE stream: returns (events, ended) where events are dicts
    {id, event, data, comment}."""
    h = {"Authorization": "Bearer " + d.token, "Accept": "text/event-stream"}
    if headers:
        h.update(headers)
    h = {k: v for k, v in h.items() if v is not None}
    c = d.conn(timeout=timeout)
    c.request("GET", path, headers=h)
    r = c.getresponse()
    check(r.status == 200, "SSE status %d" % r.status)
    check(r.getheader("Content-Type").startswith("text/event-stream"), "SSE content type")
    events, cur, ended = [], {}, False
    deadline = time.time() + timeout
    try:
        while time.time() < deadline and len(events) < max_events:
            line = r.readline()
            if not line:
                ended = True
                break
            line = line.decode().rstrip("\n")
            if line == "":
                if cur:
                    events.append(cur)
                    if until and until(cur):
                        break
                cur = {}
                continue
            if line.startswith(":"):
                cur["comment"] = line[1:].strip()
                continue
            k, _, v = line.partition(":")
            v = v[1:] if v.startswith(" ") else v
            if k == "data":
                cur["data"] = json.loads(v)
            else:
                cur[k] = v
    except socket.timeout:
        pass
    finally:
        c.close()
    return events, ended


# ---------------------------------------------------------------------------

def t_basic(d):
    """valid job -> completed; manifest files download with size + sha256;
    HEAD, Range 206, 416, If-None-Match 304; observables, log, list."""
    r = d.req("GET", "/api/v1/health", token=False)
    check(r.status == 200 and r.json()["status"] == "ok", "health")
    check(r.header("X-Request-Id"), "X-Request-Id")
    jid = d.submit(spec())
    j = d.wait(jid, ["completed", "failed"])
    check(j["state"] == "completed", "state %s error %s" % (j["state"], j["error"]))
    check(j["exit_code"] == 0 and j["attempt"] == 1, "exit/attempt %s" % j)
    check(j["progress"]["step"] == 20 and j["progress"]["fraction"] == 1, "progress %s" % j)
    check(j["spec"]["mesh"]["n"] == [8, 8, 8], "resolved spec in job")
    check(j["mode"] == "navier_stokes" and j["snapshots"] == [0, 5, 10, 15, 20], "mode/snapshots %s"
          % j)
    files = d.req("GET", "/api/v1/jobs/%s/files" % jid).json()["items"]
    names = {f["name"] for f in files}
    for want in ["spec.json", "observables.csv", "summary.json", "log.txt", "result.h5",
                 "result.xmf", "checkpoint.h5", "vtk/fields_00000005.vti", "vtk/fields.pvd"]:
        check(want in names, "manifest lacks %s: %s" % (want, sorted(names)))
    check("job.json" not in names and "fake.pid" in names, "manifest contents")
    for f in files:
        r = d.req("GET", f["href"])
        check(r.status == 200, "download %s: %d" % (f["name"], r.status))
        check(len(r.body) == f["size"], "size of %s" % f["name"])
        check(hashlib.sha256(r.body).hexdigest() == f["sha256"], "sha256 of %s" % f["name"])
        check(r.header("ETag") == '"%s"' % f["sha256"], "ETag")
        check(r.header("Content-Type") == f["media_type"], "media type of %s" % f["name"])
    h5 = [f for f in files if f["name"] == "result.h5"][0]
    check(h5["media_type"] == "application/x-hdf5", "h5 media type")
    check([f for f in files if f["name"] == "vtk/fields_00000005.vti"][0]["step"] == 5, "vti step")
    url = h5["href"]
    r = d.req("HEAD", url)
    check(r.status == 200 and int(r.header("Content-Length")) == h5["size"] and r.body == b"",
          "HEAD")
    full = d.req("GET", url).body
    r = d.req("GET", url, headers={"Range": "bytes=10-19"})
    check(r.status == 206 and r.body == full[10:20], "range 206")
    check(r.header("Content-Range") == "bytes 10-19/%d" % h5["size"], "Content-Range")
    r = d.req("GET", url, headers={"Range": "bytes=-7"})
    check(r.status == 206 and r.body == full[-7:], "suffix range")
    r = d.req("GET", url, headers={"Range": "bytes=100-"})
    check(r.status == 206 and r.body == full[100:], "open range")
    r = d.req("GET", url, headers={"Range": "bytes=%d-" % h5["size"]})
    check(r.status == 416 and r.header("Content-Range") == "bytes */%d" % h5["size"], "416")
    r = d.req("GET", url, headers={"Range": "bytes=0-1,5-6"})
    check(r.status == 200 and r.body == full, "multi-range -> 200 full")
    r = d.req("GET", url, headers={"If-None-Match": '"%s"' % h5["sha256"]})
    check(r.status == 304 and r.body == b"", "304")
    # observables: JSON columns, names/since_step filters, CSV
    o = d.req("GET", "/api/v1/jobs/%s/observables" % jid).json()
    check(o["names"][:2] == ["step", "time"] and o["columns"]["step"] == list(range(1, 21)),
          "observables %s" % o["names"])
    o = d.req("GET", "/api/v1/jobs/%s/observables?names=step,kinetic_energy&since_step=15"
              % jid).json()
    check(o["names"] == ["step", "kinetic_energy"] and o["columns"]["step"] == [16, 17, 18, 19, 20],
          "observables filter %s" % o)
    r = d.req("GET", "/api/v1/jobs/%s/observables?names=step" % jid, headers={"Accept": "text/csv"})
    check(r.status == 200 and r.header("Content-Type").startswith("text/csv") and
          r.body.decode().splitlines()[:3] == ["step", "1", "2"], "csv")
    r = d.req("GET", "/api/v1/jobs/%s/log?tail=1" % jid)
    check(r.status == 200 and r.body.decode() == "done\n", "log tail %r" % r.body)
    # list
    jid2 = d.submit(spec(steps=3))
    d.wait(jid2, ["completed"])
    r = d.req("GET", "/api/v1/jobs?limit=1")
    check('rel="next"' in r.header("Link") and "cursor=" in r.header("Link"), "Link header")
    lst = r.json()
    check([i["id"] for i in lst["items"]] == [jid2] and lst["next_cursor"], "list page 1")
    check("spec" not in lst["items"][0], "list items without spec")
    lst2 = d.req("GET", "/api/v1/jobs?limit=1&cursor=" + lst["next_cursor"]).json()
    check([i["id"] for i in lst2["items"]] == [jid] and lst2["next_cursor"] is None, "list page 2")
    lst3 = d.req("GET", "/api/v1/jobs?state=queued,running").json()
    check(lst3["items"] == [], "state filter")
    check(d.req("GET", "/api/v1/jobs?limit=500").status == 400, "limit > 200")
    check(d.req("GET", "/api/v1/jobs?state=bogus").status == 400, "bad state")
    check(d.req("GET", "/api/v1/jobs?cursor=zz").status == 400, "bad cursor")
    info = d.req("GET", "/api/v1/info").json()
    check(info["limits"]["max_body"] == 65536 and "features" in info, "info")


def t_errors(d):
    """400 malformed JSON, 415, 413, 422 with all errors, limits, 404, 405,
    401, 421, dry run, idempotency."""
    # the last four are accepted by cJSON and refused by the engine's strict
    # scan (leading zero, "1.", raw control character, invalid UTF-8): 400
    # as well, whichever parser notices (issue 13 item 9)
    for bad in ['{"mode":', '{"a":1} trailing', '[1,2', '', '{"a":NaN}', '{"a":1,}',
                '{"steps":01}', '{"steps":1.}', '{"name":"a\tb"}', b'{"name":"\xc3\x28"}']:
        r = d.req("POST", "/api/v1/jobs", bad)
        check(r.status == 400, "malformed %r -> %d" % (bad, r.status))
        check(r.header("Content-Type") == "application/problem+json", "problem+json")
        p = r.json()
        check(p["status"] == 400 and p["type"].endswith("/bad-request"), "problem body")
    r = d.req("POST", "/api/v1/jobs", json.dumps(spec()), ctype="text/plain")
    check(r.status == 415, "415 -> %d" % r.status)
    r = d.req("POST", "/api/v1/jobs", json.dumps(spec()), ctype=None)
    check(r.status == 415, "no content type -> %d" % r.status)
    big = json.dumps(spec(name="x" * 70000))
    r = d.req("POST", "/api/v1/jobs", big)
    check(r.status == 413, "413 -> %d" % r.status)
    # the same without Content-Length (chunked)
    c = d.conn()
    c.putrequest("POST", "/api/v1/jobs")
    c.putheader("Authorization", "Bearer " + d.token)
    c.putheader("Content-Type", "application/json")
    c.putheader("Transfer-Encoding", "chunked")
    c.endheaders()
    data = big.encode()
    try:
        for i in range(0, len(data), 8192):
            chunk = data[i:i + 8192]
            c.send(b"%x\r\n%s\r\n" % (len(chunk), chunk))
        c.send(b"0\r\n\r\n")
        r = c.getresponse()
        check(r.status == 413, "chunked 413 -> %d" % r.status)
    except (BrokenPipeError, ConnectionResetError):
        pass  # dropping the connection is also acceptable
    c.close()
    r = d.req("POST", "/api/v1/jobs", json.dumps(spec()), headers={"Transfer-Encoding": "gzip"})
    check(r.status in (400, 501), "TE gzip -> %d" % r.status)
    bad = {"name": "x", "mode": "navier_stokes", "mesh": {"n": [7, 8, 8]}, "steps": 2.5,
           "grdi": 1}
    r = d.req("POST", "/api/v1/jobs", bad)
    check(r.status == 422, "422 -> %d %s" % (r.status, r.body))
    p = r.json()
    ptrs = {e["pointer"] for e in p["errors"]}
    check({"/mesh/n/0", "/steps", "/grdi"} <= ptrs, "all errors listed: %s" % p["errors"])
    check(all(e["detail"] for e in p["errors"]), "details")
    check(p["error"]["code"] == "validation" and p["error"]["field"] == p["errors"][0]["pointer"],
          "error member %s" % p.get("error"))
    r = d.req("POST", "/api/v1/jobs", spec() | {"mesh": {"n": [256, 256, 512]}})
    check(r.status == 422 and r.json()["errors"][0]["pointer"] == "/mesh/n", "grid limit %s" % r.body)
    r = d.req("POST", "/api/v1/jobs?dry_run=1", spec())
    check(r.status == 200 and r.json()["valid"] is True and "spec" in r.json(), "dry run")
    check(d.req("GET", "/api/v1/jobs").json()["items"] == [], "dry run stores nothing")
    # idempotency
    r1 = d.req("POST", "/api/v1/jobs", spec(steps=2), headers={"Idempotency-Key": "k1"})
    r2 = d.req("POST", "/api/v1/jobs", spec(steps=2), headers={"Idempotency-Key": "k1"})
    check(r1.status == 201 and r2.status == 200 and r1.json()["id"] == r2.json()["id"], "idem")
    r3 = d.req("POST", "/api/v1/jobs", spec(steps=3), headers={"Idempotency-Key": "k1"})
    check(r3.status == 422, "idem other body -> %d" % r3.status)
    # 404 / 405 / 401 / 421
    check(d.req("GET", "/api/v1/jobs/01ARZ3NDEKTSV4RRFFQ69G5FAV").status == 404, "unknown job")
    check(d.req("GET", "/api/v1/jobs/nonsense/files").status == 404, "bad id")
    check(d.req("GET", "/api/v1/nothing").status == 404, "unknown path")
    r = d.req("PUT", "/api/v1/jobs", "{}")
    check(r.status == 405 and "POST" in r.header("Allow"), "405 %d %s" % (r.status, r.headers))
    r = d.req("GET", "/api/v1/info", token=False)
    check(r.status == 401 and r.header("WWW-Authenticate").startswith("Bearer"), "401 none")
    r = d.req("GET", "/api/v1/info", token="wrong" * 8)
    check(r.status == 401 and "invalid_token" in r.header("WWW-Authenticate"), "401 wrong")
    r = d.req("GET", "/api/v1/jobs", token=False, headers={"Authorization": "Basic abc"})
    check(r.status == 401, "basic auth rejected")
    r = d.req("GET", "/api/v1/info?access_token=" + d.token, token=False)
    check(r.status == 401, "no token in the URL")
    r = d.req("GET", "/api/v1/health", token=False, headers={"Host": "evil.example"})
    check(r.status == 421, "Host check -> %d" % r.status)
    r = d.req("GET", "/api/v1/health", token=False, headers={"Host": "localhost:%d" % d.port})
    check(r.status == 200, "Host localhost")
    # big header -> 431 from libmicrohttpd
    r = d.req("GET", "/api/v1/health", token=False, headers={"X-Big": "a" * 40000})
    check(r.status == 431, "431 -> %d" % r.status)


def t_session(d):
    """POST /session sets an HttpOnly cookie accepted instead of the header."""
    r = d.req("POST", "/api/v1/session", token=False)
    check(r.status == 401, "session without token")
    r = d.req("POST", "/api/v1/session")
    check(r.status == 204, "session %d" % r.status)
    cookie = r.header("Set-Cookie")
    check("HttpOnly" in cookie and "SameSite=Strict" in cookie and "Path=/" in cookie, cookie)
    value = cookie.split(";")[0]
    check(d.token not in value, "cookie is not the token")
    r = d.req("GET", "/api/v1/info", token=False, headers={"Cookie": value})
    check(r.status == 200, "cookie auth %d" % r.status)
    r = d.req("GET", "/api/v1/info", token=False, headers={"Cookie": "spflow_session=bad"})
    check(r.status == 401, "bad cookie")
    r = d.req("DELETE", "/api/v1/session", token=False)
    check(r.status == 204 and "Max-Age=0" in r.header("Set-Cookie"), "clear cookie")
    ev, _ = sse_events(d, "/api/v1/events", headers={"Authorization": None, "Cookie": value},
                       until=lambda e: e.get("comment") == "ping", timeout=5)
    check(any(e.get("comment") == "ping" for e in ev), "SSE with cookie, heartbeat")


def raw(port, text, timeout=5):
    """Send raw request bytes, return the status line's code (0 if closed)."""
    s = socket.create_connection(("127.0.0.1", port))
    s.settimeout(timeout)
    try:
        s.sendall(text if isinstance(text, bytes) else text.encode())
        data = b""
        while b"\r\n" not in data:
            k = s.recv(4096)
            if not k:
                break
            data += k
    except (ConnectionResetError, BrokenPipeError):
        data = b""
    finally:
        s.close()
    parts = data.split(b" ", 2)
    return int(parts[1]) if len(parts) > 1 and parts[1].isdigit() else 0


def t_session_revoke(d):
    """issue 13 item 5: session ids are random, stored server-side and
    revoked by DELETE /session (a kept copy of the cookie stops working);
    two sessions are independent; a restart keeps them, a new token not."""
    cookies = []
    for _ in range(2):
        r = d.req("POST", "/api/v1/session")
        check(r.status == 204, "session")
        cookies.append(r.header("Set-Cookie").split(";")[0])
    check(cookies[0] != cookies[1], "a new random id per session")
    for f in os.listdir(d.data):
        if f.startswith("jobs.db"):
            check(cookies[0].split("=")[1].encode() not in open(os.path.join(d.data, f), "rb").read(),
                  "the session id itself is not stored (%s)" % f)
    for c in cookies:
        check(d.req("GET", "/api/v1/info", token=False, headers={"Cookie": c}).status == 200, "ok")
    r = d.req("DELETE", "/api/v1/session", token=False,
              headers={"Cookie": cookies[0], "Origin": "http://127.0.0.1:%d" % d.port})
    check(r.status == 204 and "Max-Age=0" in r.header("Set-Cookie"), "logout %d" % r.status)
    r = d.req("GET", "/api/v1/info", token=False, headers={"Cookie": cookies[0]})
    check(r.status == 401, "revoked cookie refused: %d" % r.status)
    check(d.req("GET", "/api/v1/info", token=False, headers={"Cookie": cookies[1]}).status == 200,
          "the other session lives on")
    d.stop()
    d.start()
    check(d.req("GET", "/api/v1/info", token=False, headers={"Cookie": cookies[1]}).status == 200,
          "sessions survive a restart")
    d.stop()
    open(os.path.join(d.data, "token"), "w").write("f" * 64 + "\n")
    d.start()
    check(d.req("GET", "/api/v1/info", token=False, headers={"Cookie": cookies[1]}).status == 401,
          "a new token ends every session")


def t_csrf(d):
    """issue 13 item 4: a cookie-authenticated POST/DELETE from another origin
    (another localhost port) is refused 403 and changes nothing; the page's
    own origin, Sec-Fetch-Site: same-origin and the bearer header work."""
    jid = d.submit(spec(name="fake:delay=0.1", steps=200))
    d.wait_step(jid, 1)
    cookie = d.req("POST", "/api/v1/session").header("Set-Cookie").split(";")[0]
    own = "http://127.0.0.1:%d" % d.port
    for h in ({"Origin": "http://127.0.0.1:%d" % (d.port + 1)},
              {"Origin": "http://localhost:%d" % d.port},
              {"Origin": "null"},
              {"Sec-Fetch-Site": "same-site"},
              {"Sec-Fetch-Site": "cross-site", "Origin": own},
              {}):
        h = dict(h, Cookie=cookie)
        r = d.req("POST", "/api/v1/jobs/%s/cancel" % jid, token=False, headers=h)
        check(r.status == 403 and r.json()["error"]["code"] == "forbidden",
              "forged %s -> %d" % (h, r.status))
        r = d.req("POST", "/api/v1/jobs", spec(), token=False, headers=h)
        check(r.status == 403, "forged submit %s -> %d" % (h, r.status))
    check(d.job(jid)["state"] == "running", "nothing was cancelled")
    check(len(d.req("GET", "/api/v1/jobs").json()["items"]) == 1, "nothing was submitted")
    r = d.req("GET", "/api/v1/jobs/" + jid, token=False,
              headers={"Cookie": cookie, "Origin": "http://evil.example"})
    check(r.status == 200, "safe methods are not affected")
    r = d.req("POST", "/api/v1/jobs/%s/cancel" % jid, token=False,
              headers={"Cookie": cookie, "Sec-Fetch-Site": "same-origin"})
    check(r.status == 202, "same-origin cancel %d" % r.status)
    d.wait(jid, ["cancelled"])
    r = d.req("POST", "/api/v1/jobs?dry_run=1", spec(), token=False,
              headers={"Cookie": cookie, "Origin": own, "Sec-Fetch-Site": "same-origin"})
    check(r.status == 200, "own origin %d" % r.status)
    r = d.req("POST", "/api/v1/jobs?dry_run=1", spec(),
              headers={"Origin": "http://127.0.0.1:1"})
    check(r.status == 200, "bearer requests are not cookie requests: %d" % r.status)


def t_dup_headers(d):
    """issue 13 item 10: two Host headers (loopback then another name) and
    two Content-Lengths are 400; the log escapes control characters (a %0a in
    the URL cannot forge a log line)."""
    auth = "Authorization: Bearer %s\r\n" % d.token
    st = raw(d.port, "GET /api/v1/info HTTP/1.1\r\nHost: 127.0.0.1\r\nHost: evil.example\r\n"
             + auth + "\r\n")
    check(st == 400, "duplicate Host -> %d" % st)
    st = raw(d.port, "GET /api/v1/info HTTP/1.1\r\nHost: evil.example\r\nHost: 127.0.0.1\r\n"
             + auth + "\r\n")
    check(st == 400, "duplicate Host (other order) -> %d" % st)
    body = json.dumps(spec())
    st = raw(d.port, "POST /api/v1/jobs?dry_run=1 HTTP/1.1\r\nHost: 127.0.0.1\r\n" + auth +
             "Content-Type: application/json\r\nContent-Length: %d\r\nContent-Length: 2\r\n\r\n%s"
             % (len(body), body))
    check(st == 400, "two Content-Lengths -> %d" % st)
    st = raw(d.port, "POST /api/v1/jobs?dry_run=1 HTTP/1.1\r\nHost: 127.0.0.1\r\n" + auth +
             "Content-Type: application/json\r\nContent-Length: %d\r\n\r\n%s" % (len(body), body))
    check(st == 200, "one Content-Length -> %d" % st)
    st = raw(d.port, "GET /nothing%0a2026-01-01T00:00:00Z%20spflowd:%20forged HTTP/1.1\r\n"
             "Host: 127.0.0.1\r\n\r\n")
    check(st == 404, "control chars in the URL -> %d" % st)
    time.sleep(0.2)
    log = d.daemon_log()
    check("forged" in log and not any(l.startswith("2026-01-01T00:00:00Z spflowd: forged")
                                      for l in log.splitlines()), "log line forged:\n" + log)


def t_cancel(d):
    """cancel a queued job (200, cancelled) and a running one (202 ->
    cancelling -> cancelled); cancel is idempotent; DELETE rules."""
    a = d.submit(spec(name="fake:delay=0.1", steps=200))
    b = d.submit(spec(steps=5))
    d.wait_step(a, 2)
    check(d.job(b)["state"] == "queued", "max-running 1 keeps b queued")
    r = d.req("POST", "/api/v1/jobs/%s/cancel" % b)
    check(r.status == 200 and r.json()["state"] == "cancelled", "cancel queued %d" % r.status)
    r = d.req("POST", "/api/v1/jobs/%s/cancel" % b)
    check(r.status == 200 and r.json()["state"] == "cancelled", "cancel again")
    r = d.req("DELETE", "/api/v1/jobs/%s" % a)
    check(r.status == 409, "delete running -> %d" % r.status)
    r = d.req("POST", "/api/v1/jobs/%s/cancel" % a)
    check(r.status == 202 and r.json()["state"] in ("cancelling", "cancelled"), "cancel running")
    j = d.wait(a, ["cancelled", "failed", "completed"])
    check(j["state"] == "cancelled" and j["has_checkpoint"], "cancelled with checkpoint %s" % j)
    r = d.req("POST", "/api/v1/jobs/%s/cancel" % a)
    check(r.status == 200 and r.json()["state"] == "cancelled", "cancel terminal")
    check(d.req("POST", "/api/v1/jobs/01ARZ3NDEKTSV4RRFFQ69G5FAV/cancel").status == 404, "404")
    # an engine that ignores SIGTERM is killed after the grace period (3 s)
    c = d.submit(spec(name="fake:delay=0.1;ignore_term", steps=500))
    d.wait_step(c, 1)
    t0 = time.time()
    check(d.req("POST", "/api/v1/jobs/%s/cancel" % c).status == 202, "cancel c")
    j = d.wait(c, ["cancelled", "failed"], timeout=15)
    check(j["state"] == "cancelled" and 2.5 < time.time() - t0 < 10, "SIGKILL after grace")
    r = d.req("DELETE", "/api/v1/jobs/%s" % a)
    check(r.status == 204, "delete %d" % r.status)
    check(d.req("GET", "/api/v1/jobs/%s" % a).status == 404, "deleted")
    check(not os.path.exists(os.path.join(d.data, "jobs", a)), "job dir removed")


def t_resume(d):
    """a cancelled job resumes from its checkpoint (with more steps)."""
    a = d.submit(spec(name="fake:delay=0.05;ckpt=1000", steps=400))
    d.wait_step(a, 8)
    d.req("POST", "/api/v1/jobs/%s/cancel" % a)
    j = d.wait(a, ["cancelled"])
    stopped = j["progress"]["step"]
    check(stopped >= 8, "stopped at %d" % stopped)
    r = d.req("POST", "/api/v1/jobs/%s/resume" % a, {"stepz": 3})
    check(r.status == 422, "bad resume body")
    r = d.req("POST", "/api/v1/jobs/%s/resume" % a, {"steps": stopped + 10})
    check(r.status == 201 and r.header("Location") == "/api/v1/jobs/" + a, "resume %d %s" %
          (r.status, r.body))
    j = d.wait(a, ["completed", "failed"])
    check(j["state"] == "completed" and j["attempt"] == 2, "resumed run %s" % j)
    check(j["spec"]["steps"] == stopped + 10, "new steps in spec")
    summ = json.loads(d.req("GET", "/api/v1/jobs/%s/files/summary.json" % a).body)
    check(summ["resumed_from"] is not None and summ["resumed_from"] >= stopped - 1,
          "continued from the checkpoint: %s" % summ)
    obs = d.req("GET", "/api/v1/jobs/%s/observables?names=step" % a).json()["columns"]["step"]
    check(obs == list(range(1, stopped + 11)), "observables continue without gaps")
    r = d.req("POST", "/api/v1/jobs/%s/resume" % a)
    check(r.status == 201, "resume of a completed job with a checkpoint")
    d.wait(a, ["completed"])
    # no checkpoint -> 409
    b = d.submit(spec(name="fake:fail_at=2;ckpt=0", steps=10))
    j = d.wait(b, ["failed", "completed"])
    check(j["state"] == "failed" and "blow-up" in j["error"], "fail reason %s" % j["error"])
    r = d.req("POST", "/api/v1/jobs/%s/resume" % b)
    check(r.status == 409, "resume without checkpoint -> %d" % r.status)


def t_sse(d):
    """per-job SSE: progress events, terminal state ends the stream;
    Last-Event-ID replay; global stream and heartbeats."""
    glob = {}

    def global_reader():
        glob["ev"], _ = sse_events(d, "/api/v1/events", timeout=15,
                                   until=lambda e: e.get("event") == "state" and
                                   e["data"]["state"] == "completed")
    t = threading.Thread(target=global_reader)
    t.start()
    time.sleep(0.3)
    a = d.submit(spec(name="fake:delay=0.05", steps=30))
    ev, ended = sse_events(d, "/api/v1/jobs/%s/events" % a, timeout=20)
    check(ended, "per-job stream ended")
    kinds = [e.get("event") for e in ev if "event" in e]
    check(kinds[0] == "state", "first event is the state: %s" % kinds[:3])
    prog = [e for e in ev if e.get("event") == "progress"]
    check(len(prog) >= 10, "progress events: %d" % len(prog))
    p = prog[-1]["data"]
    for k in ["job", "step", "steps", "time", "fraction", "steps_per_s", "eta_s", "observables"]:
        check(k in p, "progress field %s" % k)
    check(p["job"] == a and "kinetic_energy" in p["observables"], "progress data")
    ids = [int(e["id"]) for e in ev if "id" in e]
    check(ids == sorted(ids) and len(set(ids)) == len(ids), "ids increase")
    last = ev[-1]
    check(last["event"] == "state" and last["data"]["state"] == "completed", "terminal last")
    check(any(e.get("event") == "log" for e in ev), "log events")
    # replay after the 5th progress event
    mid = prog[4]
    ev2, ended2 = sse_events(d, "/api/v1/jobs/%s/events" % a, timeout=10,
                             headers={"Last-Event-ID": mid["id"]})
    check(ended2, "replay stream ended")
    ids2 = [int(e["id"]) for e in ev2 if "id" in e]
    check(ids2 and ids2[0] > int(mid["id"]) and ids2 == [i for i in ids if i > int(mid["id"])],
          "replay = the events after Last-Event-ID")
    # a finished job's stream: one state event, then the end
    ev3, ended3 = sse_events(d, "/api/v1/jobs/%s/events" % a, timeout=5)
    check(ended3 and [e.get("event") for e in ev3 if "event" in e] == ["state"], "finished job")
    # the same stream as NDJSON (Accept: application/x-ndjson)
    c = d.conn(timeout=10)
    c.request("GET", "/api/v1/jobs/%s/events" % a, headers={
        "Authorization": "Bearer " + d.token, "Accept": "application/x-ndjson",
        "Last-Event-ID": mid["id"]})
    r = c.getresponse()
    check(r.getheader("Content-Type") == "application/x-ndjson", "ndjson content type")
    lines = [json.loads(x) for x in r.read().decode().splitlines()]
    c.close()
    check([x["id"] for x in lines if "id" in x] == [i for i in ids if i > int(mid["id"])] and
          lines[-1]["event"] == "state" and lines[-1]["data"]["state"] == "completed", "ndjson")
    t.join(20)
    gev = glob.get("ev", [])
    check(any(e.get("event") == "progress" and e["data"]["job"] == a for e in gev),
          "global stream carries progress")
    # heartbeat (1 s in tests)
    ev4, _ = sse_events(d, "/api/v1/events", timeout=4, until=lambda e: e.get("comment") == "ping")
    check(any(e.get("comment") == "ping" for e in ev4), "heartbeat")
    check(d.req("GET", "/api/v1/jobs/01ARZ3NDEKTSV4RRFFQ69G5FAV/events").status == 404, "404")


def t_kill9(d):
    """kill -9 of the daemon while a job runs; restart -> the job resumes
    from its checkpoint and completes; queued jobs stay queued, in order."""
    a = d.submit(spec(name="fake:delay=0.05;ckpt=5", steps=60))
    b = d.submit(spec(steps=3))
    d.wait_step(a, 12)
    d.stop(signal.SIGKILL)
    d.start()
    j = d.wait(a, ["completed", "failed"], timeout=40)
    check(j["state"] == "completed" and j["attempt"] == 2, "after restart %s" % j)
    summ = json.loads(d.req("GET", "/api/v1/jobs/%s/files/summary.json" % a).body)
    check(summ["resumed_from"] and summ["resumed_from"] >= 10, "resumed %s" % summ)
    jb = d.wait(b, ["completed"])
    check(jb["attempt"] == 1, "queued job ran once")
    check(d.job(a)["finished_at"] <= jb["started_at"], "order kept")


def t_crash(d):
    """killing the engine fails the job with a reason; the daemon serves on."""
    a = d.submit(spec(name="fake:delay=0.05", steps=500))
    d.wait_step(a, 3)
    pid = int(open(os.path.join(d.data, "jobs", a, "fake.pid")).read())
    os.kill(pid, signal.SIGKILL)
    j = d.wait(a, ["failed", "completed", "cancelled"])
    check(j["state"] == "failed" and "signal 9" in j["error"], "crash reason %s" % j["error"])
    check(j["exit_code"] == 137, "exit code 137")
    check(d.req("GET", "/api/v1/health", token=False).status == 200, "still healthy")
    b = d.submit(spec(steps=3))
    check(d.wait(b, ["completed", "failed"])["state"] == "completed", "next job runs")
    # an engine that cannot be executed
    d2 = Daemon(engine="/nonexistent/engine").start()
    try:
        c = d2.submit(spec(steps=3))
        j = d2.wait(c, ["failed"])
        check("127" in j["error"] or "status" in j["error"], "exec failure %s" % j["error"])
    finally:
        d2.cleanup(True)


def t_quota(d):
    """a run that outgrows --disk-quota fails cleanly with a message."""
    a = d.submit(spec(name="fake:delay=0.05;grow=100000", steps=400))
    j = d.wait(a, ["failed", "completed"], timeout=30)
    check(j["state"] == "failed" and "disk quota" in j["error"], "quota %s" % j)
    check(d.req("GET", "/api/v1/health", token=False).status == 200, "healthy")
    b = d.submit(spec(steps=3))
    check(d.wait(b, ["completed", "failed"])["state"] == "completed", "next job fine")


def t_traversal(d):
    """only manifest names are served: .., %2e%2e%2f, absolute, symlinks -> 404."""
    a = d.submit(spec(steps=5))
    d.wait(a, ["completed"])
    base = "/api/v1/jobs/%s/files/" % a
    secret = os.path.join(d.data, "secret.txt")
    open(secret, "w").write("secret")
    for p in ["../../token", "..%2f..%2ftoken", "%2e%2e/%2e%2e/token", "%2e%2e%2f%2e%2e%2ftoken",
              "/etc/passwd", "%2fetc%2fpasswd", "job.json", "vtk/../spec.json",
              "..%5c..%5ctoken", "nonexistent", ".", "vtk"]:
        r = d.req("GET", base + p)
        check(r.status == 404, "%s -> %d" % (p, r.status))
        check(b"secret" not in r.body and d.token.encode() not in r.body, "no leak " + p)
    jobdir = os.path.join(d.data, "jobs", a)
    os.symlink(secret, os.path.join(jobdir, "link.txt"))
    check(d.req("GET", base + "link.txt").status == 404, "planted symlink")
    # a manifest file replaced by a symlink after publication
    os.unlink(os.path.join(jobdir, "summary.json"))
    os.symlink(secret, os.path.join(jobdir, "summary.json"))
    r = d.req("GET", base + "summary.json")
    check(r.status == 404 and b"secret" not in r.body, "symlink swap -> %d" % r.status)
    os.rename(os.path.join(jobdir, "vtk"), os.path.join(jobdir, "vtk.real"))
    os.symlink(os.path.join(jobdir, "vtk.real"), os.path.join(jobdir, "vtk"))
    check(d.req("GET", base + "vtk/fields_00000005.vti").status == 404, "symlinked dir")
    # static files
    web = os.path.join(d.data, "web")
    for p in ["/../token", "/%2e%2e/token", "/ui/../../token", "/ui/%2e%2e/%2e%2e/token",
              "/.hidden"]:
        r = d.req("GET", p, token=False)
        check(r.status == 404, "static %s -> %d" % (p, r.status))
    r = d.req("GET", "/", token=False)
    check(r.status == 200 and r.header("Content-Type").startswith("text/html"), "index")
    r = d.req("GET", "/ui/", token=False)
    check(r.status == 200 and r.header("Content-Type").startswith("text/html"), "/ui/")
    r = d.req("GET", "/ui/js/app.js", token=False)
    check(r.status == 200 and r.header("Content-Type").startswith("text/javascript"), "ui js")
    r = d.req("GET", "/", token=False)
    check("default-src 'self'" in (r.header("Content-Security-Policy") or ""), "CSP on the page")
    # only the page is served from web/: not its package files or node_modules
    for p in ["/ui/package.json", "/package.json", "/ui/node_modules/x/i.js"]:
        r = d.req("GET", p, token=False)
        check(r.status == 404, "static %s -> %d" % (p, r.status))
    del web


def t_concurrent(d):
    """50 clients submit and poll at once: no errors, no lost or duplicated job."""
    n = 50
    ids, errors = [None] * n, []
    glob = {}

    def global_reader():
        glob["ev"], _ = sse_events(d, "/api/v1/events", timeout=100, max_events=100000,
                                   until=lambda e: glob.get("stop"))
    reader = threading.Thread(target=global_reader)
    reader.start()
    time.sleep(0.3)

    def client(i):
        try:
            jid = d.submit(spec(steps=2, name="fake:delay=0.01;c%d" % i),
                           headers={"Idempotency-Key": "c%d" % i})
            ids[i] = jid
            d.wait(jid, ["completed"], timeout=90)
        except Exception as e:  # noqa: BLE001 - report every failure
            errors.append("%d: %r" % (i, e))
    th = [threading.Thread(target=client, args=(i,)) for i in range(n)]
    for t in th:
        t.start()
    for t in th:
        t.join(120)
    check(not errors, "client errors: %s" % errors[:5])
    check(len(set(ids)) == n, "unique ids")
    glob["stop"] = True
    d.req("POST", "/api/v1/jobs/%s/cancel" % ids[0])  # one more event ends the reader
    reader.join(20)
    seqs = {}
    for e in glob.get("ev", []):
        if e.get("event") == "state":
            seqs.setdefault(e["data"]["job"], []).append(e["data"]["state"])
    for jid in ids:
        check(seqs.get(jid) == ["queued", "running", "completed"],
              "state events of %s in order: %s" % (jid, seqs.get(jid)))
    seen, cursor = [], None
    while True:
        q = "/api/v1/jobs?limit=7" + ("&cursor=" + cursor if cursor else "")
        page = d.req("GET", q).json()
        seen += [i["id"] for i in page["items"]]
        cursor = page["next_cursor"]
        if not cursor:
            break
    check(sorted(seen) == sorted(ids) and len(seen) == n, "list holds each job once")
    check(seen == sorted(seen, reverse=True), "newest first")


def t_slice(d):
    """slice of phi/u from result.h5 (float32 LE + shape headers); particles."""
    if not MKH5:
        return SKIP
    import struct
    a = d.submit(spec(steps=3))
    d.wait(a, ["completed"])
    base = "/api/v1/jobs/%s/" % a
    r = d.req("GET", base + "slice?field=phi&axis=z&index=2")
    check(r.status == 200, "slice %d %s" % (r.status, r.body))
    check(r.header("X-Shape") == "6,8" and r.header("X-Step") == "20", "shape/step")
    v = struct.unpack("<48f", r.body)
    check(v[0] == 220 and v[9] == 220 + 1 + 10, "phi values %s" % list(v[:10]))
    check(float(r.header("X-Min")) == 220 and float(r.header("X-Max")) == 220 + 7 + 50, "min/max")
    check(float(r.header("X-Time")) == 10, "time")
    r = d.req("GET", base + "slice?field=phi&axis=x&index=3&step=10")
    check(r.header("X-Shape") == "4,6" and r.header("X-Step") == "10", "axis x")
    v = struct.unpack("<24f", r.body)
    check(v[0] == 13 and v[1] == 23 and v[6] == 113, "axis x values")
    r = d.req("GET", base + "slice?field=phi&axis=y&index=1")
    check(r.header("X-Shape") == "4,8", "axis y")
    r = d.req("GET", base + "slice?field=u&axis=z&index=0&component=mag")
    check(abs(struct.unpack("<f", r.body[:4])[0] - 6.0) < 1e-5, "|u|")
    r = d.req("GET", base + "slice?field=velocity&axis=z&index=0&component=1&step=10")
    check(abs(struct.unpack("<f", r.body[:4])[0] - 2.0) < 1e-6, "u_y")
    check(d.req("GET", base + "slice?field=phi&axis=q").status == 422, "bad axis")
    check(d.req("GET", base + "slice?field=bogus").status == 422, "bad field")
    check(d.req("GET", base + "slice?field=phi&axis=z&index=99").status == 422, "bad index")
    check(d.req("GET", base + "slice?field=phi&step=15").status == 404, "no such step")
    check(d.req("GET", base + "slice?field=pressure").status == 404, "field not stored")
    p = d.req("GET", base + "particles").json()
    check(p["n"] == 3 and p["step"] == 20 and p["radius"] == [1.5, 2.5, 3.5], "particles %s" % p)
    check(p["position"][0] == [2, 3, 4], "positions")
    check(p["box"] == [8, 6, 4] and p["species"] == [0, 1, 1], "box/species %s" % p)
    p = d.req("GET", base + "particles?step=10").json()
    check(p["position"][0] == [1, 2, 3], "particles at step 10")
    check(d.req("GET", base + "particles?step=11").status == 404, "no particle frame")


def t_shutdown(d):
    """SIGTERM with an SSE client and a running job: streams end, the daemon
    exits, the job is interrupted and resumes at the next start."""
    a = d.submit(spec(name="fake:delay=0.05;ckpt=1000", steps=80))
    d.wait_step(a, 5)
    res = {}

    def reader():
        res["ev"], res["ended"] = sse_events(d, "/api/v1/events", timeout=20)
    t = threading.Thread(target=reader)
    t.start()
    time.sleep(0.3)
    t0 = time.time()
    rc = d.stop(signal.SIGTERM, timeout=20)
    check(rc == 0 and time.time() - t0 < 10, "clean exit rc %s in %.1fs" % (rc, time.time() - t0))
    t.join(5)
    check(res.get("ended"), "SSE stream ended at shutdown")
    d.start()
    j = d.wait(a, ["completed", "failed"], timeout=40)
    check(j["state"] == "completed" and j["attempt"] == 2, "resumed after restart %s" % j)
    summ = json.loads(d.req("GET", "/api/v1/jobs/%s/files/summary.json" % a).body)
    check(summ["resumed_from"] and summ["resumed_from"] >= 5, "from its checkpoint")


def t_rank_memory(d):
    """--max-rank-memory against the per-mode estimate: the walls method's
    doubled grid (48 doubles per point) is refused at 128^3 under 0.5 GB,
    the same box in Lees-Edwards (24, no doubled grid) fits."""
    def shear(method):
        return spec(mode="shear", mesh={"n": [128, 128, 128]}, steps=2,
                    shear={"rate": 0.001, "method": method})
    r = d.req("POST", "/api/v1/jobs?dry_run=1", shear("walls"))
    check(r.status == 422 and r.json()["errors"][0]["pointer"] == "/mesh/n" and
          "48 doubles per grid point" in r.json()["errors"][0]["detail"],
          "walls over the memory limit %s" % r.body)
    r = d.req("POST", "/api/v1/jobs?dry_run=1", shear("lees_edwards"))
    check(r.status == 200, "lees_edwards within the memory limit %s" % r.body)


def t_queue_limits(d):
    """--max-queued -> 503 + Retry-After; priority runs first; non-loopback
    bind refused without an explicit token."""
    a = d.submit(spec(name="fake:delay=0.05", steps=40))
    d.wait_step(a, 1)
    low = d.submit(spec(steps=2), query="?priority=-5")
    high = d.submit(spec(steps=2), query="?priority=7")
    r = d.req("POST", "/api/v1/jobs", spec(steps=2))
    check(r.status == 503 and r.header("Retry-After"), "queue full -> %d" % r.status)
    check(d.job(high)["priority"] == 7, "priority stored")
    jl = d.wait(low, ["completed"], timeout=30)
    jh = d.wait(high, ["completed"], timeout=30)
    check(jh["started_at"] <= jl["started_at"] and
          d.job(high)["finished_at"] <= jl["started_at"], "priority order")
    many = spec(steps=2, mesh={"n": [16, 16, 16]},
                particles={"radius": 2, "xi": 1, "species": [{"count": 2}]})
    r = d.req("POST", "/api/v1/jobs?dry_run=1", many)
    check(r.status == 422 and r.json()["errors"][0]["pointer"] == "/particles/species" and
          "limit of 1" in r.json()["errors"][0]["detail"], "particle limit %s" % r.body)
    d2 = Daemon(args=["--min-free", "1000000T"]).start()
    try:
        r = d2.req("POST", "/api/v1/jobs", spec(steps=2))
        check(r.status == 507, "nearly full disk -> %d" % r.status)
    finally:
        d2.cleanup(True)
    tmp = tempfile.mkdtemp(prefix="spflowd-test-")
    p = subprocess.run([SPFLOWD, "--listen", "0.0.0.0:0", "--data", tmp], capture_output=True,
                       timeout=10)
    check(p.returncode != 0 and b"refusing" in p.stderr, "non-loopback bind refused")
    shutil.rmtree(tmp, ignore_errors=True)


def open_streams(d, n):
    """n raw /api/v1/events connections, each checked to answer 200."""
    socks = []
    for i in range(n):
        c = socket.create_connection(("127.0.0.1", d.port))
        c.sendall(("GET /api/v1/events HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer %s"
                   "\r\n\r\n" % d.token).encode())
        c.settimeout(5)
        check(c.recv(4096).startswith(b"HTTP/1.1 200"), "stream %d opened" % i)
        socks.append(c)
    return socks


def t_limits(d):
    """--conn-timeout closes a half-sent request (slowloris); SSE streams
    outlive it thanks to heartbeats; --per-ip-limit refuses the excess."""
    s = socket.create_connection(("127.0.0.1", d.port))
    s.sendall(b"GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n")
    s.settimeout(10)
    t0 = time.time()
    try:
        data = s.recv(100)
    except ConnectionResetError:
        data = b""
    el = time.time() - t0
    check(data == b"" and 1.0 < el < 6, "slowloris closed after %.1fs (%r)" % (el, data))
    s.close()
    streams = open_streams(d, 4)
    refused = False
    try:
        c = d.conn(timeout=5)
        c.request("GET", "/api/v1/health")
        c.getresponse().read()
    except (ConnectionResetError, http.client.RemoteDisconnected, BrokenPipeError):
        refused = True
    check(refused, "5th connection from one address refused")
    time.sleep(3)  # past the 2 s idle timeout: heartbeats keep the streams
    for i, c in enumerate(streams):
        got = c.recv(4096)
        check(b"ping" in got, "stream %d alive after the timeout: %r" % (i, got[:80]))
        c.close()
    time.sleep(2)  # a closed stream frees its slot at its next heartbeat write
    check(d.req("GET", "/api/v1/health", token=False).status == 200, "served again")


def trickle(port, first, gap, stop_after):
    """A connection that sends `first` then one more header byte every `gap`
    seconds (a slow-loris client).  Returns (seconds until the daemon closed
    it, or None if still open after stop_after)."""
    s = socket.create_connection(("127.0.0.1", port))
    t0 = time.time()
    try:
        s.sendall(first)
        s.settimeout(gap)
        while time.time() - t0 < stop_after:
            try:
                if s.recv(4096) == b"":
                    return time.time() - t0
            except socket.timeout:
                pass
            s.sendall(b"X")
    except (ConnectionResetError, BrokenPipeError):
        return time.time() - t0
    finally:
        s.close()
    return None


def t_slow_clients(d):
    """issue 13 item 1: the request deadline cuts slow-loris clients that keep
    sending (the idle timeout alone never does), an idle connection and a
    trickled body; while they are open the request budget still serves."""
    hdr = b"GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: "
    results = [None] * 24
    def one(i):
        results[i] = trickle(d.port, hdr, 0.4, 8)
    ts = [threading.Thread(target=one, args=(i,)) for i in range(len(results))]
    for t in ts:
        t.start()
    time.sleep(0.5)
    for i in range(20):  # 24 slow connections take nothing from the others
        check(d.req("GET", "/api/v1/health", token=False).status == 200, "served while slow")
    for t in ts:
        t.join()
    check(all(r is not None and 1.5 < r < 4.5 for r in results),
          "slow-loris connections cut at the 2 s request deadline: %s" % results)
    # a POST whose body trickles in
    body_hdr = ("POST /api/v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer %s\r\n"
                "Content-Type: application/json\r\nContent-Length: 1000\r\n\r\n{" % d.token)
    el = trickle(d.port, body_hdr.encode(), 0.4, 8)
    check(el is not None and 1.5 < el < 4.5, "trickled body cut after %s s" % el)
    # a connection that sends nothing, and a kept-alive one after its response
    s = socket.create_connection(("127.0.0.1", d.port))
    s.settimeout(8)
    t0 = time.time()
    try:
        got = s.recv(100)
    except ConnectionResetError:
        got = b""
    el = time.time() - t0
    check(got == b"" and 1.5 < el < 4.5, "silent connection closed after %.1fs" % el)
    s.close()
    c = d.conn(timeout=8)
    c.request("GET", "/api/v1/health")
    r = c.getresponse()
    r.read()
    check(r.status == 200, "keep-alive request")
    t0 = time.time()
    try:
        got = c.sock.recv(100)
    except ConnectionResetError:
        got = b""
    el = time.time() - t0
    check(got == b"" and 1.5 < el < 4.5, "idle kept-alive connection closed after %.1fs" % el)
    c.close()
    check("did not send a complete request within 2 s" in d.daemon_log(), "logged")


def t_slow_budget(d):
    """with the whole request budget (--conn-limit 6, no stream slots) held by
    slow-loris clients, the daemon serves again within the deadline."""
    hdr = b"GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: "
    ts = [threading.Thread(target=trickle, args=(d.port, hdr, 0.3, 6)) for _ in range(6)]
    for t in ts:
        t.start()
    time.sleep(0.5)
    t0 = time.time()
    ok = False
    refused = 0
    while time.time() - t0 < 6 and not ok:
        try:
            c = d.conn(timeout=5)
            c.request("GET", "/api/v1/health")
            ok = c.getresponse().status == 200
            c.close()
        except (ConnectionResetError, http.client.RemoteDisconnected, BrokenPipeError):
            refused += 1
            time.sleep(0.1)
    for t in ts:
        t.join()
    check(refused > 0, "the slow clients held the whole budget")
    check(ok, "served again after the slow clients' deadline (%.1fs)" % (time.time() - t0))


def t_streams(d):
    """issue 13 item 1: event streams have their own budget (--max-streams 3):
    the 4th gets 503 + Retry-After, requests are still served while 3 are
    open, and a stream whose client went away frees its slot within ~1 s."""
    socks = open_streams(d, 3)
    r = d.req("GET", "/api/v1/events")
    check(r.status == 503 and r.header("Retry-After") and b"--max-streams" in r.body,
          "4th stream: %d %s" % (r.status, r.body[:200]))
    info = d.req("GET", "/api/v1/info").json()
    check(info["connections"]["streams"] == 3 and info["limits"]["max_streams"] == 3,
          "info: %s" % info["connections"])
    for i in range(30):
        check(d.req("GET", "/api/v1/health", token=False).status == 200, "requests served")
    socks.pop().close()
    t0 = time.time()
    while time.time() - t0 < 5:
        c = d.conn(timeout=5)
        c.request("GET", "/api/v1/events", headers={"Authorization": "Bearer " + d.token})
        r = c.getresponse()
        st = r.status
        c.close()
        if st == 200:
            break
        time.sleep(0.2)
    check(st == 200 and time.time() - t0 < 4, "slot freed after %.1fs" % (time.time() - t0))
    for c in socks:
        c.close()


def t_load(d):
    """issue 13 item 1: 200 concurrent clients, 10,000 mixed requests, 50 SSE
    subscribers open the whole time: 0 errors (timings are bench/'s job)."""
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..",
                                    "bench"))
    import spflowd_load
    jobs = [d.submit(spec(steps=10)) for _ in range(2)]
    for j in jobs:
        d.wait(j, ["completed"])
    # scripts/fuzz tsan runs a smaller load (ThreadSanitizer is ~10x slower)
    clients = int(os.environ.get("SP_LOAD_CLIENTS", 200))
    n = int(os.environ.get("SP_LOAD_REQUESTS", 10000))
    streams = int(os.environ.get("SP_LOAD_STREAMS", 50))
    res = spflowd_load.run_load(d.port, d.token, clients=clients, requests=n, streams=streams,
                                job_ids=jobs)
    check(res["n"] == n, "requests made: %d" % res["n"])
    check(not res["errors"], "%d errors, e.g. %s" % (len(res["errors"]), res["errors"][:5]))
    check(res["streams_open"] == streams and res["streams_closed_early"] == 0,
          "streams: %d open, %d closed early" % (res["streams_open"],
                                                 res["streams_closed_early"]))
    print("load: %.0f requests/s, p99 %.0f ms (not asserted)" % (res["rps"], 1e3 * res["p99"]))


def t_fuzz(d):
    """mutated JSON bodies, Range headers, query strings and raw garbage:
    only the documented statuses, and the daemon keeps serving."""
    import random
    rnd = random.Random(12345)
    base = json.dumps(spec(steps=3)).encode()
    extras = [b"\\u0000", b"1e400", b"NaN", b"\xff\xfe", b"[" * 3000, b"{\"a\":" * 500, b"-",
              b"3000000000", b"\"\"", b"null", b",", b"}", b"\x00"]
    for i in range(300):
        b = bytearray(base)
        for _ in range(rnd.randint(1, 4)):
            op = rnd.randint(0, 3)
            pos = rnd.randint(0, len(b))
            if op == 0 and b:
                b[min(pos, len(b) - 1)] = rnd.randint(0, 255)
            elif op == 1:
                b[pos:pos] = rnd.choice(extras)
            elif op == 2:
                del b[pos:pos + rnd.randint(1, 10)]
            else:
                b = b[:pos]
        r = d.req("POST", "/api/v1/jobs?dry_run=1", bytes(b))
        check(r.status in (200, 400, 413, 422), "fuzz body %d -> %d: %r" % (i, r.status, bytes(b)))
        if r.status != 200:
            check(r.header("Content-Type") == "application/problem+json", "problem type")
    a = d.submit(spec(steps=3))
    d.wait(a, ["completed"])
    url = "/api/v1/jobs/%s/files/summary.json" % a
    size = len(d.req("GET", url).body)
    pieces = ["bytes=", "-", ",", "0", "1", "99999999999999999999999", "a", " ", "=", "5", "*"]
    for i in range(200):
        rng = "".join(rnd.choice(pieces) for _ in range(rnd.randint(1, 8)))
        r = d.req("GET", url, headers={"Range": rng})
        check(r.status in (200, 206, 416), "Range %r -> %d" % (rng, r.status))
        if r.status == 206:
            a0, a1 = map(int, r.header("Content-Range").split()[1].split("/")[0].split("-"))
            check(len(r.body) == a1 - a0 + 1 and 0 <= a0 <= a1 < size, "206 bounds %r" % rng)
    for q in ["?limit=-1", "?limit=1e3", "?limit=", "?cursor=c", "?cursor=c0", "?cursor=cffffffffffffffffff",
              "?state=,", "?state=queued,queued,queued,queued,queued,queued,queued,queued",
              "?limit=00000000000000000000000000050"]:
        r = d.req("GET", "/api/v1/jobs" + q)
        check(r.status in (200, 400), "list %s -> %d" % (q, r.status))
    for q in ["?tail=-1", "?tail=x", "?tail=99999999999999999999", "?since_step=x",
              "?names=,,,", "?step=-3", "?field=phi&index=-1", "?axis=zz", "?component=3"]:
        for ep in ["log", "observables", "slice", "particles"]:
            r = d.req("GET", "/api/v1/jobs/%s/%s%s" % (a, ep, q))
            check(r.status in (200, 400, 404, 422, 503), "%s%s -> %d" % (ep, q, r.status))
    raw = [b"\x00\x01\x02garbage\r\n\r\n", b"GET / HTTP/9.9\r\nHost: 127.0.0.1\r\n\r\n",
           b"GET /" + b"a" * 40000 + b" HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n",
           b"POST /api/v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 99999999999999999999999"
           b"\r\n\r\n", b"GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX: a\x00b\r\n\r\n",
           b"\r\n" * 1000, bytes(rnd.randint(0, 255) for _ in range(5000))]
    for blob in raw:
        c = socket.create_connection(("127.0.0.1", d.port))
        c.settimeout(5)
        try:
            c.sendall(blob)
            c.recv(4096)
        except (socket.timeout, ConnectionResetError, BrokenPipeError):
            pass
        c.close()
    check(d.req("GET", "/api/v1/health", token=False).status == 200, "alive after fuzz")
    check(d.req("GET", "/api/v1/jobs").json()["items"][0]["id"] == a, "store intact")


def t_examples(d):
    """GET /examples lists examples/<name>/spec.json; /schema/job."""
    r = d.req("GET", "/api/v1/examples")
    check(r.status == 200, "examples")
    items = r.json()
    check([i["name"] for i in items] == ["alpha", "beta"] and items[0]["spec"]["steps"] == 3,
          "examples %s" % items)
    r = d.req("GET", "/api/v1/schema/job")
    check(r.status == 200 and "properties" in r.json(), "schema")


def t_client(d):
    """spflow submit|status|watch|fetch against the daemon."""
    env = dict(os.environ, SPFLOW_URL="http://127.0.0.1:%d" % d.port, SPFLOW_TOKEN=d.token)
    tmp = tempfile.mkdtemp(prefix="spflow-client-")
    try:
        jf = os.path.join(tmp, "job.json")
        json.dump(spec(steps=10), open(jf, "w"))
        p = subprocess.run([SPFLOW, "submit", jf], capture_output=True, env=env, timeout=20)
        check(p.returncode == 0, "submit rc %d %s" % (p.returncode, p.stderr))
        jid = p.stdout.decode().strip()
        check(len(jid) == 26, "submit prints the id: %r" % p.stdout)
        p = subprocess.run([SPFLOW, "watch", jid], capture_output=True, env=env, timeout=30)
        check(p.returncode == 0 and b"completed" in p.stdout, "watch %d %s %s" %
              (p.returncode, p.stdout[-300:], p.stderr))
        p = subprocess.run([SPFLOW, "status", jid], capture_output=True, env=env, timeout=20)
        check(p.returncode == 0 and b"completed" in p.stdout, "status %s" % p.stdout)
        p = subprocess.run([SPFLOW, "status", jid, "--json"], capture_output=True, env=env,
                           timeout=20)
        check(json.loads(p.stdout)["state"] == "completed", "status --json")
        out = os.path.join(tmp, "out")
        p = subprocess.run([SPFLOW, "fetch", jid, "-o", out], capture_output=True, env=env,
                           timeout=20)
        check(p.returncode == 0, "fetch %d %s" % (p.returncode, p.stderr))
        check(os.path.exists(os.path.join(out, "vtk", "fields_00000005.vti")) and
              os.path.exists(os.path.join(out, "result.h5")), "fetched files")
        p = subprocess.run([SPFLOW, "fetch", jid, "summary.json", "-o", out + "2"],
                           capture_output=True, env=env, timeout=20)
        check(p.returncode == 0 and os.listdir(out + "2") == ["summary.json"], "fetch one")
        bad = os.path.join(tmp, "bad.json")
        open(bad, "w").write('{"mode":"navier_stokes","mesh":{"n":[7,8,8]},"steps":0}')
        p = subprocess.run([SPFLOW, "submit", bad], capture_output=True, env=env, timeout=20)
        check(p.returncode == 2 and b"/mesh/n/0" in p.stderr, "client shows 422 errors %s" %
              p.stderr)
        env2 = dict(env, SPFLOW_TOKEN="x" * 64)
        p = subprocess.run([SPFLOW, "status", jid], capture_output=True, env=env2, timeout=20)
        check(p.returncode != 0 and b"401" in p.stderr, "client reports 401")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def t_real_engine(d):
    """REAL ENGINE: a small job through the real `spflow run` (not the fake)."""
    s = {"name": "real-engine-smoke", "mode": "navier_stokes", "mesh": {"n": [8, 8, 8]},
         "particles": {"radius": 2, "xi": 1, "species": [{"count": 1}], "init": {"type": "fcc"}},
         "steps": 10, "output": {"every": 5, "particles_every": 2, "formats": ["hdf5", "vtk"]}}
    r = d.req("POST", "/api/v1/jobs", s)
    check(r.status == 201, "submit %d %s" % (r.status, r.body))
    a = r.json()["id"]
    j = d.wait(a, ["completed", "failed"], timeout=120)
    check(j["state"] == "completed", "real engine: %s %s\n%s" % (
        j["state"], j["error"], d.req("GET", "/api/v1/jobs/%s/log?tail=20" % a).body.decode()))
    names = {f["name"] for f in d.req("GET", "/api/v1/jobs/%s/files" % a).json()["items"]}
    for want in ["observables.csv", "result.h5", "summary.json", "checkpoint.h5", "msd.csv",
                 "vacf.csv", "analysis.json"]:
        check(want in names, "real engine output %s missing: %s" % (want, sorted(names)))
    # the trajectory analysis (particle frames every 2 steps: 6 frames) served as CSV and JSON
    r = d.req("GET", "/api/v1/jobs/%s/files/msd.csv" % a)
    check(r.status == 200 and r.header("Content-Type").startswith("text/csv") and
          r.body.decode().startswith("lag,lag_time,msd_x,msd_y,msd_z,msd,samples\n") and
          len(r.body.decode().splitlines()) == 7, "msd.csv %d %s" % (r.status, r.body[:200]))
    r = d.req("GET", "/api/v1/jobs/%s/files/analysis.json" % a)
    check(r.status == 200 and r.header("Content-Type").startswith("application/json") and
          r.json()["frames"] == 6 and r.json()["frame_interval_steps"] == 2, "analysis.json %s" % r.body)
    # a particle frame between the snapshots (step 2; snapshots at 0, 5, 10)
    r = d.req("GET", "/api/v1/jobs/%s/particles?step=2" % a)
    check(r.status == 200 and r.json()["step"] == 2 and r.json()["n"] == 1, "frame at step 2: %s" % r.body)
    r = d.req("GET", "/api/v1/jobs/%s/particles?steps=1" % a)
    check(r.status == 200 and r.json()["steps"] == [0, 2, 4, 6, 8, 10] and r.json()["step"] == 10,
          "the frames' steps: %s" % r.body[:300])
    check("steps" not in d.req("GET", "/api/v1/jobs/%s/particles" % a).json(), "steps only when asked")
    check(d.req("GET", "/api/v1/jobs/%s/particles?steps=2" % a).status == 422, "steps=2 refused")
    o = d.req("GET", "/api/v1/jobs/%s/observables?names=step" % a).json()
    check(o["columns"]["step"] and o["columns"]["step"][-1] == 10, "observables %s" % o)
    r = d.req("GET", "/api/v1/jobs/%s/slice?field=phi&axis=z" % a)
    check(r.status in (200, 404), "slice from the real result.h5: %d %s" % (r.status, r.body))
    if r.status == 200:
        rows, cols = map(int, r.header("X-Shape").split(","))
        check(len(r.body) == 4 * rows * cols and (rows, cols) == (8, 8), "slice size")
    # cancel a longer real run (SIGTERM -> checkpoint, exit 143) and resume it
    s2 = dict(s, name="real-engine-resume", steps=100000, mesh={"n": [16, 16, 16]})
    s2["output"] = {"every": 1000, "checkpoint_every": 0}
    b = d.submit(s2)
    d.wait_step(b, 3, timeout=60)
    check(d.req("POST", "/api/v1/jobs/%s/cancel" % b).status == 202, "cancel real run")
    j = d.wait(b, ["cancelled", "failed", "completed"], timeout=60)
    check(j["state"] == "cancelled" and j["exit_code"] == 143 and j["has_checkpoint"],
          "real cancel -> checkpoint: %s" % j)
    stopped = j["progress"]["step"]
    ck = [f for f in d.req("GET", "/api/v1/jobs/%s/files" % b).json()["items"]
          if f["name"] == "checkpoint.h5"][0]
    check(ck["step"] == stopped, "progress ends at the checkpoint step %s %s" % (ck, stopped))
    r = d.req("POST", "/api/v1/jobs/%s/resume" % b, {"steps": stopped})
    check(r.status == 422, "resume to a step not beyond the checkpoint -> %d" % r.status)
    r = d.req("POST", "/api/v1/jobs/%s/resume" % b, {"steps": stopped + 15})
    check(r.status == 201, "resume real run %d %s" % (r.status, r.body))
    j = d.wait(b, ["completed", "failed"], timeout=120)
    check(j["state"] == "completed" and j["attempt"] == 2, "real resume: %s %s" % (
        j["state"], j["error"]))
    steps = d.req("GET", "/api/v1/jobs/%s/observables?names=step" % b).json()["columns"]["step"]
    check(steps[-1] == stopped + 15 and len(steps) == len(set(steps)),
          "resumed observables end at %d, no duplicates" % (stopped + 15))


TESTS = {
    "basic": (t_basic, []),
    "errors": (t_errors, []),
    "session": (t_session, []),
    "cancel": (t_cancel, []),
    "resume": (t_resume, []),
    "sse": (t_sse, []),
    "kill9": (t_kill9, []),
    "crash": (t_crash, []),
    "quota": (t_quota, ["--disk-quota", "300K"]),
    "traversal": (t_traversal, []),
    "concurrent": (t_concurrent, ["--max-running", "4", "--per-ip-limit", "200",
                                  "--conn-limit", "400"]),
    "slice": (t_slice, []),
    "shutdown": (t_shutdown, []),
    "queue_limits": (t_queue_limits, ["--max-queued", "2", "--max-particles", "1"]),
    "rank_memory": (t_rank_memory, ["--max-rank-memory", "500000000"]),
    "examples": (t_examples, []),
    "fuzz": (t_fuzz, []),
    "limits": (t_limits, ["--conn-timeout", "2", "--per-ip-limit", "4"]),
    "client": (t_client, []),
    "slow_clients": (t_slow_clients, ["--request-timeout", "2"]),
    "slow_budget": (t_slow_budget, ["--request-timeout", "2", "--conn-limit", "6",
                                    "--max-streams", "0"]),
    "streams": (t_streams, ["--max-streams", "3"]),
    "load": (t_load, []),
    "session_revoke": (t_session_revoke, []),
    "csrf": (t_csrf, []),
    "dup_headers": (t_dup_headers, []),
    "real_engine": (t_real_engine, None),
}


def run(name):
    fn, args = TESTS[name]
    extra = []
    engine = None
    data = tempfile.mkdtemp(prefix="spflowd-test-")
    if args is None:
        engine = ""  # the default: the spflow next to spflowd
        args = []
    if name == "examples":
        ex = os.path.join(data, "examples")
        for n, steps in [("beta", 4), ("alpha", 3)]:
            os.makedirs(os.path.join(ex, n))
            json.dump(spec(steps=steps), open(os.path.join(ex, n, "spec.json"), "w"))
        os.makedirs(os.path.join(ex, "broken"))
        open(os.path.join(ex, "broken", "spec.json"), "w").write("{")
        extra = ["--examples", ex]
    if name == "traversal":
        web = os.path.join(data, "web")
        os.makedirs(web)
        open(os.path.join(web, "index.html"), "w").write("<!doctype html><title>t</title>")
        os.makedirs(os.path.join(web, "js"), exist_ok=True)
        os.makedirs(os.path.join(web, "node_modules", "x"), exist_ok=True)
        open(os.path.join(web, "js", "app.js"), "w").write("export {};\n")
        open(os.path.join(web, "package.json"), "w").write("{}\n")
        open(os.path.join(web, "node_modules", "x", "i.js"), "w").write("export {};\n")
        open(os.path.join(web, ".hidden"), "w").write("hidden")
        extra = ["--web", web]
    d = Daemon(data=data, args=args + extra, engine=engine)
    ok = False
    t0 = time.time()
    try:
        d.start()
        rc = fn(d)
        d.stop()
        rep = d.sanitizer_report()
        check(rep is None, "sanitizer report in the daemon log:\n%s" % rep)
        ok = True
        if rc == SKIP:
            print("SKIP %s" % name)
            return SKIP
        print("ok   %s (%.1fs)" % (name, time.time() - t0))
        return 0
    except Fail as e:
        print("FAIL %s: %s" % (name, e), file=sys.stderr)
        return 1
    finally:
        d.cleanup(ok)


def main():
    names = sys.argv[1:] or list(TESTS)
    worst = 0
    for n in names:
        if n not in TESTS:
            print("unknown test " + n, file=sys.stderr)
            return 2
        rc = run(n)
        if rc == 1:
            worst = 1
    return worst if len(names) > 1 else rc


if __name__ == "__main__":
    sys.exit(main())
