#!/usr/bin/env python3
"""Load benchmark for spflowd (python3 stdlib only, 127.0.0.1 only).

    bench/spflowd_load.py [--spflowd PATH] [--engine PATH] [--clients 200]
                          [--requests 10000] [--streams 50] [-- EXTRA spflowd ARGS]

Starts a daemon on 127.0.0.1 port 0 with a temporary data directory and the
fake engine (tests/server/fake_engine.py), submits a few short jobs, opens
--streams SSE subscribers on /api/v1/events and keeps them open, then lets
--clients threads send --requests requests in all (a mix of health, info,
job list, job, observables, files, log and dry-run submits; one connection
per request, as a browser or curl without keep-alive does).  Prints
requests/s and the p50/p90/p99/max latency, the errors (any status other
than the expected one, or a refused/reset connection) and whether every
stream stayed open.

run_load() is also the load test of tests/server (test_server.py load),
which asserts zero errors and never a time.
"""
import argparse
import http.client
import json
import os
import select
import socket
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
FAKE = os.path.join(HERE, "..", "tests", "server", "fake_engine.py")


def small_spec(name="fake:delay=0.005", steps=10):
    return {"name": name, "mode": "navier_stokes", "mesh": {"n": [8, 8, 8]}, "steps": steps,
            "output": {"every": 5, "checkpoint_every": 5, "formats": ["hdf5"]}}


def request(port, token, method, path, body=None, timeout=30):
    h = {"Authorization": "Bearer " + token, "Host": "127.0.0.1:%d" % port}
    if body is not None:
        body = json.dumps(body).encode()
        h["Content-Type"] = "application/json"
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        c.request(method, path, body=body, headers=h)
        r = c.getresponse()
        data = r.read()
        return r.status, data
    finally:
        c.close()


class Streams:
    """n SSE subscribers on one thread: each must get its 200 and keep
    receiving (heartbeats or events) until stop()."""

    def __init__(self, port, token, n, path="/api/v1/events"):
        self.socks, self.errors, self.bytes = [], [], 0
        for i in range(n):
            s = socket.create_connection(("127.0.0.1", port), timeout=10)
            head = b""
            try:
                s.sendall(("GET %s HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nAuthorization: Bearer %s"
                           "\r\nAccept: text/event-stream\r\n\r\n" % (path, port, token)).encode())
                while b"\r\n\r\n" not in head:
                    k = s.recv(4096)
                    if not k:
                        break
                    head += k
            except OSError as e:
                head = repr(e).encode()
            if not head.startswith(b"HTTP/1.1 200"):
                self.errors.append("stream %d: %r" % (i, head[:80]))
                s.close()
                continue
            s.setblocking(False)
            self.socks.append(s)
        self.closed = 0
        self.run = True
        self.t = threading.Thread(target=self._loop, daemon=True)
        self.t.start()

    def _loop(self):
        live = list(self.socks)
        while self.run and live:
            rd, _, _ = select.select(live, [], [], 0.2)
            for s in rd:
                try:
                    k = s.recv(65536)
                except (BlockingIOError, InterruptedError):
                    continue
                except OSError:
                    k = b""
                if not k:
                    self.closed += 1
                    live.remove(s)
                else:
                    self.bytes += len(k)

    def stop(self):
        self.run = False
        self.t.join()
        for s in self.socks:
            s.close()
        return len(self.socks), self.closed


def run_load(port, token, clients=200, requests=10000, streams=50, job_ids=None):
    """Returns a dict: n, errors (list of strings), rps, p50/p90/p99/max (s),
    streams_open, streams_closed_early."""
    jobs = job_ids or []
    sub = Streams(port, token, streams) if streams else None
    jid = jobs[0] if jobs else "00000000000000000000000000"
    mix = [
        ("GET", "/api/v1/health", None, 200),
        ("GET", "/api/v1/info", None, 200),
        ("GET", "/api/v1/jobs?limit=20", None, 200),
        ("GET", "/api/v1/jobs/" + jid, None, 200),
        ("GET", "/api/v1/jobs/%s/observables" % jid, None, 200),
        ("GET", "/api/v1/jobs/%s/files" % jid, None, 200),
        ("GET", "/api/v1/jobs/%s/log?tail=5" % jid, None, 200),
        ("POST", "/api/v1/jobs?dry_run=1", small_spec(), 200),
    ]
    lat, errors = [], []
    lock = threading.Lock()
    counter = [0]

    def worker():
        mine, errs = [], []
        while True:
            with lock:
                i = counter[0]
                if i >= requests:
                    break
                counter[0] += 1
            m, p, b, want = mix[i % len(mix)]
            t0 = time.perf_counter()
            try:
                st, _ = request(port, token, m, p, b)
                if st != want:
                    errs.append("%s %s -> %d" % (m, p, st))
            except Exception as e:  # refused, reset, timeout: all errors
                errs.append("%s %s -> %s" % (m, p, type(e).__name__))
            mine.append(time.perf_counter() - t0)
        with lock:
            lat.extend(mine)
            errors.extend(errs)

    t0 = time.perf_counter()
    threads = [threading.Thread(target=worker) for _ in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0
    opened, closed = sub.stop() if sub else (0, 0)
    if sub:
        errors.extend(sub.errors)
    lat.sort()

    def q(f):
        return lat[min(len(lat) - 1, int(f * len(lat)))] if lat else float("nan")

    return {"n": len(lat), "errors": errors, "rps": len(lat) / wall, "wall": wall,
            "p50": q(0.50), "p90": q(0.90), "p99": q(0.99), "max": lat[-1] if lat else 0,
            "streams_open": opened, "streams_closed_early": closed}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--spflowd", default=os.path.join(HERE, "..", "build", "bin", "spflowd"))
    ap.add_argument("--engine", default=FAKE)
    ap.add_argument("--clients", type=int, default=200)
    ap.add_argument("--requests", type=int, default=10000)
    ap.add_argument("--streams", type=int, default=50)
    ap.add_argument("extra", nargs="*", help="extra spflowd arguments (after --)")
    a = ap.parse_args()
    data = tempfile.mkdtemp(prefix="spflowd-bench-")
    log = open(os.path.join(data, "daemon.log"), "wb")
    p = subprocess.Popen([a.spflowd, "--listen", "127.0.0.1:0", "--data", data, "--engine",
                          a.engine] + a.extra, stdout=subprocess.PIPE, stderr=log)
    try:
        line = p.stdout.readline().decode()
        port = int(line.strip().rsplit(":", 1)[1])
        token = open(os.path.join(data, "token")).read().strip()
        jobs = []
        for i in range(3):
            st, body = request(port, token, "POST", "/api/v1/jobs", small_spec())
            if st == 201:
                jobs.append(json.loads(body)["id"])
        end = time.time() + 30
        while jobs and time.time() < end:
            st, body = request(port, token, "GET", "/api/v1/jobs/" + jobs[-1])
            if st == 200 and json.loads(body)["state"] in ("completed", "failed"):
                break
            time.sleep(0.1)
        res = run_load(port, token, a.clients, a.requests, a.streams, jobs)
        print("spflowd load: %d clients, %d requests, %d SSE streams (%s)" % (
            a.clients, res["n"], a.streams, " ".join(a.extra) or "default limits"))
        print("  requests/s %.0f   p50 %.1f ms   p90 %.1f ms   p99 %.1f ms   max %.1f ms" % (
            res["rps"], 1e3 * res["p50"], 1e3 * res["p90"], 1e3 * res["p99"], 1e3 * res["max"]))
        kinds = {}
        for e in res["errors"]:
            k = e.split(" -> ")[-1] if " -> " in e else "stream refused"
            kinds[k] = kinds.get(k, 0) + 1
        print("  errors %d %s   streams open %d/%d, closed early %d" % (
            len(res["errors"]), kinds or "", res["streams_open"], a.streams,
            res["streams_closed_early"]))
        return 0 if not res["errors"] else 1
    finally:
        p.terminate()
        p.wait()
        log.close()
        subprocess.call(["rm", "-rf", data])


if __name__ == "__main__":
    sys.exit(main())
