#!/usr/bin/env python3
"""A notebook-style tour of the Python client (python/spflow_client.py).

Start a daemon first (scripts/demo does, or build/bin/spflowd), then run
this file, or paste the cells into Jupyter:

    pip install ./python           # or: PYTHONPATH=python python3 examples/python/walkthrough.py
"""
# %% connect: the token and port of the local daemon ($SPFLOW_DATA or ~/spflow-data)
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "python"))
from spflow_client import Client, SpflowError  # noqa: E402

c = Client.from_data_dir()
print(c.info()["version"], "at", c.url)

# %% a job document: the single-sphere example, shortened
here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
spec = json.load(open(os.path.join(here, "single_sphere", "spec.json")))
spec["steps"] = 400

# %% validate first: the resolved spec, with every default and derived number
resolved = c.submit(spec, dry_run=True)
print("dt =", resolved["derived"]["dt"], " volume fraction =", resolved["derived"]["volume_fraction"])

# %% a mistake is reported field by field
try:
    c.submit(dict(spec, mesh={"n": [30, 32, 32]}))
except SpflowError as e:
    print(e)

# %% run it and follow its progress bar
job = c.submit(spec)
print(job.id, job.wait(progress=True))

# %% the time series (a pandas DataFrame when pandas is installed)
obs = job.observables(names=["step", "time", "vp_y"])
print("settling velocity vp_y at the end:", list(obs["vp_y"])[-1])

# %% the files, checked against their sha256
for f in job.files():
    print("%-28s %10d bytes" % (f["name"], f["size"]))
print(job.fetch(["summary.json", "observables.csv"], dest="out/" + job.id))

# %% continue the same job to 800 steps from its checkpoint
job.resume(steps=800).wait(progress=True)
