"""spflow_client: a Python client of spflowd, the spflow job daemon.

One file, standard library only (pandas is used when installed).  The API
it speaks is server/API.md (OpenAPI document at /api/v1/openapi.json).

    from spflow_client import Client
    c = Client.from_data_dir()              # token and port of a local daemon
    job = c.submit("examples/single_sphere/spec.json")
    job.wait(progress=True)                 # a progress bar on stderr
    obs = job.observables()                 # pandas DataFrame, else dict of lists
    job.fetch(["summary.json"], "out/")     # sha256-checked downloads

Install from a clone: ``pip install ./python`` (package ``spflow-client``).
"""
import hashlib
import http.client
import json
import os
import sys
import time
import urllib.parse

__all__ = ["Client", "Job", "SpflowError"]
__version__ = "0.1.0"

TERMINAL = ("completed", "failed", "cancelled", "interrupted")


class SpflowError(Exception):
    """An error answer of the daemon (RFC 9457 problem), or a client-side
    failure (status None).  ``errors`` lists every invalid field of a 422 as
    dicts with ``pointer``, ``rule`` and ``detail``."""

    def __init__(self, message, status=None, problem=None):
        super().__init__(message)
        self.status = status
        self.problem = problem or {}
        self.errors = self.problem.get("errors", [])

    def __str__(self):
        text = super().__str__()
        for e in self.errors:
            text += "\n  %s: %s" % (e.get("pointer") or "/", e.get("detail", "?"))
        return text


def default_data_dir():
    """$SPFLOW_DATA, else ~/spflow-data: the default of spflowd, the spflow
    command line and scripts/demo."""
    return os.environ.get("SPFLOW_DATA") or os.path.join(os.path.expanduser("~"), "spflow-data")


class Client:
    """A connection to one spflowd: ``Client("http://127.0.0.1:8080", token)``."""

    def __init__(self, url="http://127.0.0.1:8080", token=None, timeout=60):
        u = urllib.parse.urlsplit(url)
        if u.scheme != "http":
            raise ValueError("spflowd speaks plain http on loopback: %r" % url)
        self.url = url.rstrip("/")
        self.host = u.hostname or "127.0.0.1"
        self.port = u.port or 80
        self.prefix = u.path.rstrip("/")
        self.token = token
        self.timeout = timeout

    @classmethod
    def from_data_dir(cls, path=None, url=None):
        """The daemon whose data directory is ``path`` (default
        $SPFLOW_DATA, else ~/spflow-data): its token and port files."""
        path = path or default_data_dir()
        tf = os.path.join(path, "token")
        try:
            token = open(tf).read().strip()
        except OSError as e:
            raise SpflowError("no token: cannot read %s (%s); start spflowd --data %s or "
                              "pass Client(url, token)" % (tf, e.strerror, path)) from None
        if url is None:
            url = os.environ.get("SPFLOW_URL")
        if not url:
            try:
                url = "http://127.0.0.1:%d" % int(open(os.path.join(path, "port")).read())
            except (OSError, ValueError):
                url = "http://127.0.0.1:8080"
        return cls(url, token)

    # ---- HTTP -------------------------------------------------------------
    def _conn(self, timeout=None):
        return http.client.HTTPConnection(self.host, self.port,
                                          timeout=timeout if timeout else self.timeout)

    def _headers(self, extra=None):
        h = {"Accept": "application/json"}
        if self.token:
            h["Authorization"] = "Bearer " + self.token
        h.update(extra or {})
        return h

    def request(self, method, path, body=None, headers=None, raw=False):
        """One call; the decoded JSON answer (or bytes with raw=True).
        Raises SpflowError for any status >= 400."""
        h = self._headers(headers)
        if body is not None and not isinstance(body, (bytes, str)):
            body = json.dumps(body)
        if isinstance(body, str):
            body = body.encode()
        if body is not None:
            h.setdefault("Content-Type", "application/json")
        c = self._conn()
        try:
            c.request(method, self.prefix + path, body=body, headers=h)
            r = c.getresponse()
            data = r.read()
            status, ctype = r.status, r.getheader("Content-Type", "")
        except OSError as e:
            raise SpflowError("cannot reach spflowd at %s: %s" % (self.url, e)) from None
        finally:
            c.close()
        if status >= 400:
            problem = {}
            try:
                problem = json.loads(data)
            except ValueError:
                pass
            msg = "HTTP %d %s" % (status, problem.get("title", ""))
            if problem.get("detail"):
                msg += ": " + problem["detail"]
            raise SpflowError(msg.strip(), status, problem)
        if raw:
            return data
        if not data:
            return None
        return json.loads(data) if "json" in ctype else data.decode()

    # ---- jobs ---------------------------------------------------------------
    def info(self):
        """Version, limits, features and queue counts."""
        return self.request("GET", "/api/v1/info")

    def backends(self):
        """The execution backends the daemon offers: [{"name": "local",
        "default": True, ...}, {"name": "slurm", "partition": ...}]."""
        return self.info().get("backends", [])

    def submit(self, spec, dry_run=False, priority=0, resources=None):
        """Submit a job document (a dict, a JSON text, or a path to one).
        ``resources`` (a dict: backend, ranks, threads, nodes, walltime,
        partition) replaces the document's "resources" object, e.g.
        ``resources={"backend": "slurm", "ranks": 4, "walltime": 3600}``.
        Returns the Job, or with dry_run=True the resolved spec (dict);
        an invalid document raises SpflowError with every error."""
        if isinstance(spec, str) and not spec.lstrip().startswith("{"):
            with open(spec) as f:
                spec = f.read()
        if resources is not None:
            spec = dict(json.loads(spec) if isinstance(spec, str) else spec)
            spec["resources"] = dict(resources)
        q = "?dry_run=1" if dry_run else ""
        if priority:
            q += ("&" if q else "?") + "priority=%d" % int(priority)
        ans = self.request("POST", "/api/v1/jobs" + q, spec)
        return ans["spec"] if dry_run else Job(self, ans)

    def jobs(self, state=None):
        """Every job, newest first (``state``: a name or a list of names)."""
        out, cursor = [], None
        while True:
            q = {"limit": "200"}
            if state:
                q["state"] = state if isinstance(state, str) else ",".join(state)
            if cursor:
                q["cursor"] = cursor
            page = self.request("GET", "/api/v1/jobs?" + urllib.parse.urlencode(q))
            out += [Job(self, j) for j in page["items"]]
            cursor = page.get("next_cursor")
            if not cursor:
                return out

    def job(self, job_id):
        """One job by its id or any unique prefix of it."""
        if len(job_id) != 26:
            hits = [j.id for j in self.jobs() if j.id.upper().startswith(job_id.upper())]
            if len(hits) != 1:
                raise SpflowError("job id %r matches %s" % (
                    job_id, "no job" if not hits else "%d jobs: %s" % (len(hits), ", ".join(hits))))
            job_id = hits[0]
        return Job(self, self.request("GET", "/api/v1/jobs/" + job_id))


def _bar(frac, step, steps, rate, eta):
    width = 30
    frac = frac if isinstance(frac, (int, float)) and frac >= 0 else 0.0
    fill = min(width, int(frac * width + 0.5))
    if isinstance(eta, (int, float)) and eta >= 0:
        t = int(eta + 0.5)
        eta = "%dh%02dm" % (t // 3600, t // 60 % 60) if t >= 3600 else "%02d:%02d" % (t // 60, t % 60)
    else:
        eta = "--:--"
    return "\r[%s] %5.1f%%  step %d/%d  %.1f steps/s  ETA %s   " % (
        "#" * fill + "." * (width - fill), 100 * frac, step or 0, steps or 0, rate or 0.0, eta)


class Job:
    """A job of the daemon.  ``info`` is the last JSON seen (refresh())."""

    def __init__(self, client, info):
        self.client = client
        self.info = info
        self.id = info["id"]

    def __repr__(self):
        return "<Job %s %s %s>" % (self.id, self.info.get("name", ""), self.state)

    @property
    def state(self):
        return self.info.get("state")

    def _path(self, tail=""):
        return "/api/v1/jobs/%s%s" % (self.id, tail)

    def refresh(self):
        self.info = self.client.request("GET", self._path())
        return self

    def events(self, last_event_id=None):
        """The job's events as dicts {"id", "event", "data"} (SSE), from its
        current state on; reconnects after a dropped stream and ends after a
        terminal state."""
        last = last_event_id
        while True:
            h = self.client._headers({"Accept": "text/event-stream"})
            if last:
                h["Last-Event-ID"] = str(last)
            c = self.client._conn(timeout=max(self.client.timeout, 120))
            ended = False
            try:
                c.request("GET", self.client.prefix + self._path("/events"), headers=h)
                r = c.getresponse()
                if r.status >= 400:
                    body = r.read()
                    try:
                        problem = json.loads(body)
                    except ValueError:
                        problem = {}
                    raise SpflowError("HTTP %d %s" % (r.status, problem.get("title", "")),
                                      r.status, problem)
                ev = {}
                for raw in r:
                    line = raw.decode().rstrip("\r\n")
                    if not line:
                        if "data" in ev:
                            ev.setdefault("event", "message")
                            yield ev
                            if ev["event"] == "state" and ev["data"].get("state") in TERMINAL:
                                ended = True
                                return
                        ev = {}
                    elif line.startswith("id:"):
                        ev["id"] = line[3:].strip()
                        last = ev["id"]
                    elif line.startswith("event:"):
                        ev["event"] = line[6:].strip()
                    elif line.startswith("data:"):
                        ev["data"] = json.loads(line[5:].strip())
            except (OSError, http.client.HTTPException):
                pass  # the daemon restarted or the stream dropped: reconnect
            finally:
                c.close()
            if ended:
                return
            time.sleep(1)
            if self.refresh().state in TERMINAL:
                return

    def wait(self, progress=True, timeout=None):
        """Block until the job ends; returns its final state.  progress=True
        draws spflow's progress bar on stderr."""
        end = time.time() + timeout if timeout else None
        drawn = False
        for ev in self.events():
            d = ev["data"]
            if ev["event"] == "progress" and progress:
                sys.stderr.write(_bar(d.get("fraction"), d.get("step"), d.get("steps"),
                                      d.get("steps_per_s"), d.get("eta_s")))
                sys.stderr.flush()
                drawn = True
            elif ev["event"] == "state" and progress:
                if drawn:
                    sys.stderr.write("\n")
                    drawn = False
                sys.stderr.write("state: %s%s\n" % (d.get("state"),
                                                    " - " + d["error"] if d.get("error") else ""))
            if end and time.time() > end:
                break
        if drawn:
            sys.stderr.write("\n")
        return self.refresh().state

    def observables(self, names=None, since_step=None):
        """The observables.csv columns: a pandas DataFrame when pandas is
        installed, else a dict of lists (column name -> values)."""
        q = {}
        if names:
            q["names"] = ",".join(names)
        if since_step is not None:
            q["since_step"] = str(since_step)
        ans = self.client.request("GET", self._path("/observables") +
                                  ("?" + urllib.parse.urlencode(q) if q else ""))
        cols = {n: ans["columns"][n] for n in ans["names"]}
        try:
            import pandas
        except ImportError:
            return cols
        return pandas.DataFrame(cols)

    def log(self, tail=None):
        return self.client.request("GET", self._path("/log") + ("?tail=%d" % tail if tail else ""))

    def files(self):
        """The manifest: dicts with name, size, sha256, media_type, step, href."""
        return self.client.request("GET", self._path("/files"))["items"]

    def fetch(self, names=None, dest="."):
        """Download the named files (default: all) into dest, checking each
        against the manifest's sha256; returns the paths written.  A file
        whose digest differs is removed and raises SpflowError."""
        manifest = {f["name"]: f for f in self.files()}
        names = list(manifest) if names is None else ([names] if isinstance(names, str) else names)
        missing = [n for n in names if n not in manifest]
        if missing:
            raise SpflowError("not in the manifest of %s: %s" % (self.id, ", ".join(missing)))
        out = []
        for n in names:
            f = manifest[n]
            if n.startswith("/") or ".." in n.split("/"):
                raise SpflowError("refusing the file name %r" % n)
            path = os.path.join(dest, *n.split("/"))
            os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
            c = self.client._conn()
            h = hashlib.sha256()
            try:
                c.request("GET", self.client.prefix + self._path("/files/" + urllib.parse.quote(n)),
                          headers=self.client._headers({"Accept": "*/*"}))
                r = c.getresponse()
                if r.status != 200:
                    r.read()
                    raise SpflowError("HTTP %d fetching %s" % (r.status, n), r.status)
                with open(path + ".part", "wb") as w:
                    while True:
                        chunk = r.read(1 << 16)
                        if not chunk:
                            break
                        h.update(chunk)
                        w.write(chunk)
            finally:
                c.close()
            if h.hexdigest() != f["sha256"]:
                os.remove(path + ".part")
                raise SpflowError("%s: sha256 %s, manifest says %s" % (n, h.hexdigest(), f["sha256"]))
            os.replace(path + ".part", path)
            out.append(path)
        return out

    def cancel(self):
        self.info = self.client.request("POST", self._path("/cancel"))
        return self

    def resume(self, steps=None, resources=None):
        """Continue from the checkpoint (to ``steps`` in total when given;
        ``resources`` replaces where and how the next run goes)."""
        body = {}
        if steps is not None:
            body["steps"] = int(steps)
        if resources is not None:
            body["resources"] = dict(resources)
        self.info = self.client.request("POST", self._path("/resume"), body)
        return self

    @property
    def backend(self):
        """Where the job runs ("local" or "slurm"); ``scheduler_id`` and
        ``reason`` are in ``info`` (the Slurm job id, why it waits)."""
        return self.info.get("backend", "local")

    def delete(self):
        self.client.request("DELETE", self._path())
