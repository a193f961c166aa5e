#!/usr/bin/env python3
"""The OpenAPI document of spflowd (server/openapi.json, served at
/api/v1/openapi.json) against the daemon itself:

    routes     every route of the table in server/http.c is described (method
               and path), and every described operation is a route; every
               internal $ref resolves; path parameters match the templates
    responses  real responses of a scenario that touches every operation
               (success and error cases, fake engine with real HDF5 files) have
               a documented status and media type, carry the documented
               headers, and their JSON bodies validate against the schemas
               (python3-jsonschema, draft 2020-12; the job document by its
               $ref to /api/v1/schema/job, served by the same daemon)

Environment: SPFLOWD, FAKE_ENGINE, MKH5 (tests/api/CMakeLists.txt).
"""
import json
import os
import re
import sys

import jsonschema

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tests", "server"))
import test_server as ts  # noqa: E402

check = ts.check
BASE = "https://spflow.invalid"
DOC_URI = BASE + "/api/v1/openapi.json"
METHODS = ("get", "put", "post", "delete", "options", "head", "patch", "trace")


def route_table():
    """(METHOD, path template) of every /api/ route in server/http.c."""
    src = open(os.path.join(ROOT, "server", "http.c")).read()
    table = src[src.index("static const route routes[]"):]
    table = table[:table.index("};")]
    out = []
    for m, path in re.findall(r'\{"([A-Z]+)", "([^"]+)"', table):
        if path.startswith("/api/v1/"):
            out.append((m, re.sub(r"\{\*(\w+)\}", r"{\1}", path[len("/api/v1"):])))
    check(len(out) >= 15, "parsed only %d routes from http.c" % len(out))
    return out


def walk_refs(node, out):
    if isinstance(node, dict):
        for k, v in node.items():
            if k == "$ref" and isinstance(v, str):
                out.append(v)
            else:
                walk_refs(v, out)
    elif isinstance(node, list):
        for v in node:
            walk_refs(v, out)


def pointer(doc, ref):
    node = doc
    for part in ref[2:].split("/"):
        part = part.replace("~1", "/").replace("~0", "~")
        check(isinstance(node, dict) and part in node, "unresolved $ref %s" % ref)
        node = node[part]
    return node


class Spec:
    def __init__(self, doc, job_schema):
        self.doc = doc
        store = {DOC_URI: doc, BASE + "/api/v1/schema/job": job_schema}
        if "$id" in job_schema:
            store[job_schema["$id"]] = job_schema
        self.store = store
        self.seen = set()

    def deref(self, node):
        while isinstance(node, dict) and "$ref" in node and node["$ref"].startswith("#/"):
            node = pointer(self.doc, node["$ref"])
        return node

    def operation(self, method, path):
        """The path template and operation object for a concrete path."""
        p = path.split("?")[0][len("/api/v1"):]
        for tmpl, item in self.doc["paths"].items():
            rx = "^" + re.sub(r"\{(\w+)\}", lambda m: "(.+)" if m.group(1) == "name" else "([^/]+)",
                              tmpl) + "$"
            if re.match(rx, p) and method.lower() in item:
                return tmpl, item[method.lower()]
        return None, None

    def validate(self, schema, value, what):
        resolver = jsonschema.RefResolver(base_uri=DOC_URI, referrer=self.doc, store=self.store)
        v = jsonschema.Draft202012Validator(schema, resolver=resolver)
        errs = sorted(v.iter_errors(value), key=lambda e: list(e.path))
        check(not errs, "%s: %s at %s" % (what, errs[0].message[:300], list(errs[0].path))
              if errs else "")

    def check_response(self, method, path, r):
        tmpl, op = self.operation(method, path)
        if op is None and (self.operation("GET", path)[0] or self.operation("POST", path)[0]):
            # a method the path does not have: 405 + Allow, a problem body
            check(r.status == 405 and r.header("Allow"), "%s %s: %d" % (method, path, r.status))
            self.validate({"$ref": "#/components/schemas/Problem"}, json.loads(r.body),
                          "%s %s 405 body" % (method, path))
            return
        check(op is not None, "%s %s: no operation in the document" % (method, path))
        st = str(r.status)
        check(st in op["responses"] or "default" in op["responses"],
              "%s %s: status %s not documented (%s)" % (method, tmpl, st, list(op["responses"])))
        resp = self.deref(op["responses"].get(st) or op["responses"]["default"])
        self.seen.add((method.upper(), tmpl, st))
        for h in resp.get("headers", {}):
            if h == "Set-Cookie" or (h in ("Link", "Location") and r.status != 201 and h == "Location"):
                continue
            if h in ("Link",):
                continue
            check(r.header(h) is not None, "%s %s %s: header %s missing" % (method, tmpl, st, h))
        content = resp.get("content")
        if not content:
            check(len(r.body) == 0 or method == "HEAD", "%s %s %s: body without content" %
                  (method, tmpl, st))
            return
        ctype = (r.header("Content-Type") or "").split(";")[0].strip()
        if method == "HEAD":
            return
        if ctype not in content and ctype.split("/")[0] + "/*" in content:
            ctype = ctype.split("/")[0] + "/*"
        elif ctype not in content and "*/*" in content:
            ctype = "*/*"
        check(ctype in content, "%s %s %s: media type %s not documented (%s)" %
              (method, tmpl, st, ctype, list(content)))
        if ctype.endswith("json") and "schema" in content[ctype]:
            self.validate(content[ctype]["schema"], json.loads(r.body),
                          "%s %s %s body" % (method, tmpl, st))


def load(d):
    r = d.req("GET", "/api/v1/openapi.json", token=False)
    check(r.status == 200, "openapi.json without a token: %d" % r.status)
    doc = r.json()
    check(doc == json.load(open(os.path.join(ROOT, "server", "openapi.json"))),
          "the served document differs from server/openapi.json")
    check(doc["openapi"].startswith("3.1."), "not OpenAPI 3.1: %s" % doc["openapi"])
    job_schema = d.req("GET", "/api/v1/schema/job").json()
    return Spec(doc, job_schema)


def t_routes(d):
    s = load(d)
    doc = s.doc
    table = route_table()
    described = {(m.upper(), p) for p, item in doc["paths"].items() for m in item if m in METHODS}
    for m, p in table:
        check((m, p) in described, "route %s %s is not in openapi.json" % (m, p))
        if m == "GET":  # HEAD is answered for every GET
            pass
    routes = set(table)
    for m, p in described:
        check((m, p) in routes or (m == "HEAD" and ("GET", p) in routes),
              "openapi.json describes %s %s, which the daemon does not route" % (m, p))
    refs = []
    walk_refs(doc, refs)
    for ref in refs:
        if ref.startswith("#/"):
            pointer(doc, ref)
        else:
            check(ref == "/api/v1/schema/job", "external $ref %s" % ref)
    ids = set()
    for p, item in doc["paths"].items():
        names = set(re.findall(r"\{(\w+)\}", p))
        for m, o in item.items():
            if m not in METHODS:
                continue
            check(o["operationId"] not in ids, "duplicate operationId " + o["operationId"])
            ids.add(o["operationId"])
            params = [s.deref(x) for x in item.get("parameters", []) + o.get("parameters", [])]
            got = {x["name"] for x in params if x["in"] == "path"}
            check(got == names, "%s %s: path parameters %s, template has %s" % (m, p, got, names))
            check(o["responses"], "%s %s: no responses" % (m, p))
    print("routes ok: %d routes, %d operations, %d refs" % (len(table), len(described), len(refs)))


def wait(d, jid, state):
    j = d.wait(jid, [state, "failed"])
    check(j["state"] == state, "job %s failed: %s\n%s" % (
        jid, j["error"], d.req("GET", "/api/v1/jobs/%s/log?tail=20" % jid).body.decode()))


def t_responses(d):
    s = load(d)

    def call(method, path, body=None, **kw):
        r = d.req(method, path, body, **kw)
        s.check_response(method, path, r)
        return r

    call("GET", "/api/v1/health", token=False)
    call("GET", "/api/v1/openapi.json", token=False)
    call("GET", "/api/v1/info")
    call("GET", "/api/v1/info", token="wrong-token-wrong-token")
    call("GET", "/api/v1/info", headers={"Host": "example.com"})
    call("GET", "/api/v1/schema/job")
    call("GET", "/api/v1/examples")
    call("POST", "/api/v1/session")
    call("DELETE", "/api/v1/session", token=False)
    good = ts.spec(steps=6)
    call("POST", "/api/v1/jobs?dry_run=1", good)
    call("POST", "/api/v1/jobs", {"mode": "navier_stokes", "mesh": {"n": [7, 8, 8]}, "steps": 0})
    call("POST", "/api/v1/jobs", "{not json")
    call("POST", "/api/v1/jobs", good, ctype="text/plain")
    call("POST", "/api/v1/jobs", "x" * 70000)
    a = call("POST", "/api/v1/jobs", good, headers={"Idempotency-Key": "k1"}).json()["id"]
    call("POST", "/api/v1/jobs", good, headers={"Idempotency-Key": "k1"})
    call("GET", "/api/v1/jobs?limit=1")
    call("GET", "/api/v1/jobs?state=bogus")
    call("GET", "/api/v1/jobs/" + "0" * 26)
    call("PUT", "/api/v1/jobs/" + a)
    wait(d, a, "completed")
    long = call("POST", "/api/v1/jobs?priority=5", ts.spec(name="fake:delay=0.1", steps=300)).json()["id"]
    base = "/api/v1/jobs/%s" % a
    call("GET", base)
    call("GET", base + "/observables")
    call("GET", base + "/observables?names=step", headers={"Accept": "text/csv"})
    call("GET", base + "/observables?since_step=x")
    call("GET", base + "/log?tail=3")
    files = call("GET", base + "/files").json()["items"]
    name = [f for f in files if f["name"] == "summary.json"][0]
    call("GET", base + "/files/summary.json")
    call("HEAD", base + "/files/summary.json")
    call("GET", base + "/files/summary.json", headers={"Range": "bytes=0-3"})
    call("GET", base + "/files/summary.json", headers={"Range": "bytes=999999-"})
    call("GET", base + "/files/summary.json", headers={"If-None-Match": '"%s"' % name["sha256"]})
    call("GET", base + "/files/nothing.bin")
    call("GET", base + "/archive?names=summary.json,log.txt")
    call("GET", base + "/archive?names=nothing.bin")
    if ts.MKH5:
        call("GET", base + "/slice?field=phi&axis=z&index=1")
        call("GET", base + "/slice?field=phi&axis=q")
        call("GET", base + "/particles")
        call("GET", base + "/particles?step=11")
    r = call("GET", base + "/events")
    check(b"event: state" in r.body, "job event stream")
    d.wait_step(long, 1)
    call("POST", base + "/resume", {"steps": 0})
    call("POST", base + "/resume", {"steps": 8})  # queued behind the running job
    call("POST", base + "/cancel")  # queued -> cancelled
    call("POST", "/api/v1/jobs/%s/cancel" % long)
    call("DELETE", "/api/v1/jobs/%s" % long)  # 409 while cancelling, or 204
    wait(d, long, "cancelled")
    wait(d, a, "cancelled")
    call("DELETE", base)
    call("DELETE", base)
    # every documented operation was exercised at least once
    ops = {(m.upper(), p) for p, item in s.doc["paths"].items() for m in item if m in METHODS}
    hit = {(m, p) for m, p, _ in s.seen}
    missed = ops - hit - {("GET", "/events")}  # never ends: its media type is checked below
    check(not missed, "operations without a checked response: %s" % sorted(missed))
    c = d.conn(timeout=5)
    c.request("GET", "/api/v1/events", headers={"Authorization": "Bearer " + d.token})
    r = c.getresponse()
    check(r.status == 200 and r.getheader("Content-Type").startswith("text/event-stream"),
          "/events: %d %s" % (r.status, r.getheader("Content-Type")))
    c.close()
    print("responses ok: %d (method, path, status) combinations" % len(s.seen))


if __name__ == "__main__":
    name = sys.argv[1]
    fn = {"routes": t_routes, "responses": t_responses}[name]
    d = ts.Daemon()
    ok = False
    try:
        d.start()
        fn(d)
        ok = True
        print("ok " + name)
    except ts.Fail as e:
        print("FAIL %s: %s" % (name, e), file=sys.stderr)
    finally:
        d.cleanup(ok)
    sys.exit(0 if ok else 1)
