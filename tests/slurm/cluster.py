"""A one-node Slurm cluster on 127.0.0.1 for the slurm tests (ctest label
`slurm`): munged, slurmctld and slurmd started as root from a temporary
directory of their own (key, slurm.conf, spool, state, logs; no systemd, no
/etc/slurm), and stopped by pid -- also when the test fails or its process
dies (each daemon runs in the foreground as a child with PR_SET_PDEATHSIG).

    with Cluster() as c:          # skips the test (exit 77) without Slurm or root
        env = c.env               # SLURM_CONF for sbatch, squeue, ... and spflowd
        c.run("sinfo")

The configuration is the one README.md ("Running jobs on a Slurm cluster") describes.
"""
import ctypes
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

SKIP = 77


def _pdeathsig():
    # the daemon gets SIGTERM when the test process goes, however it goes
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    os.setpgrp()


def _free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def skip(why):
    print("SKIP: " + why)
    sys.exit(SKIP)


class Cluster:
    def __init__(self, cpus=None, min_job_age=600, kill_wait=30):
        for tool in ("munged", "slurmctld", "slurmd", "sbatch", "squeue", "scontrol", "scancel"):
            if not shutil.which(tool) and not os.path.exists("/usr/sbin/" + tool):
                skip("%s is not installed (scripts/deps installs slurm-wlm and munge)" % tool)
        if os.geteuid() != 0:
            skip("the Slurm fixture starts slurmd, which needs root")
        self.dir = tempfile.mkdtemp(prefix="spflow-slurm-")
        os.chmod(self.dir, 0o755)
        self.procs = []
        self.host = socket.gethostname().split(".")[0]
        line = subprocess.run(["slurmd", "-C"], capture_output=True, text=True).stdout
        node = line.splitlines()[0]
        node_cpus = int([w for w in node.split() if w.startswith("CPUs=")][0][5:])
        # the node line of `slurmd -C`, reached over loopback, with a memory
        # size any machine has (no job asks for memory)
        fields = [w for w in node.split() if not w.startswith(("RealMemory=", "NodeName="))]
        self.cpus = cpus or node_cpus
        d = self.dir
        self.ctld_port, self.slurmd_port = _free_port(), _free_port()
        conf = """ClusterName=spflowtest
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={cport}
SlurmdPort={dport}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={d}/munge.sock
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
SlurmctldLogFile={d}/slurmctld.log
SlurmdLogFile={d}/slurmd.log
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MinJobAge={age}
KillWait={kw}
InactiveLimit=0
SlurmctldTimeout=30
SlurmdTimeout=30
SchedulerParameters=sched_interval=2
TmpFS={d}/tmp
FirstJobId={first}
NodeName={host} NodeAddr=127.0.0.1 {fields} RealMemory=1000 State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
""".format(host=self.host, cport=self.ctld_port, dport=self.slurmd_port, d=d, age=min_job_age,
           kw=kill_wait, fields=" ".join(fields), first=random.randint(1000, 900000))
        # TmpFS: the PMIx plugin's per-step directories stay in here, and
        # job ids start anywhere: a step of an earlier cluster that left its
        # /tmp/spmix_appdir_<uid>_<job>.<step> behind cannot collide
        for sub in ("state", "spool", "tmp"):
            os.makedirs(os.path.join(d, sub))
        with open(os.path.join(d, "slurm.conf"), "w") as f:
            f.write(conf)
        # cgroup.conf is not needed (no cgroup plugins); an empty one quiets slurmd
        open(os.path.join(d, "cgroup.conf"), "w").close()
        self.env = dict(os.environ, SLURM_CONF=os.path.join(d, "slurm.conf"))

    def _start(self, argv, log):
        out = open(os.path.join(self.dir, log), "ab")
        p = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, env=self.env,
                             preexec_fn=_pdeathsig)
        self.procs.append(p)
        return p

    def run(self, *argv, check=True, timeout=30):
        r = subprocess.run(list(argv), capture_output=True, text=True, env=self.env,
                           timeout=timeout)
        if check and r.returncode != 0:
            raise RuntimeError("%s: exit %d: %s%s" % (" ".join(argv), r.returncode, r.stdout,
                                                     r.stderr))
        return r.stdout

    def start(self):
        d = self.dir
        subprocess.run(["mungekey", "-c", "-b", "1024", "-k", os.path.join(d, "munge.key")],
                       check=True, capture_output=True)
        self._start(["munged", "-F", "--force", "--key-file=%s/munge.key" % d,
                     "--socket=%s/munge.sock" % d, "--pid-file=%s/munged.pid" % d,
                     "--log-file=%s/munged.log" % d, "--seed-file=%s/munged.seed" % d],
                    "munged.out")
        self._wait(lambda: os.path.exists(os.path.join(d, "munge.sock")), 10, "munged")
        self._start(["slurmctld", "-D", "-i", "-f", os.path.join(d, "slurm.conf")], "slurmctld.out")
        self._wait(lambda: self.run("scontrol", "ping", check=False).find("UP") >= 0, 30,
                   "slurmctld")
        self._start(["slurmd", "-D", "-N", self.host, "-f", os.path.join(d, "slurm.conf")],
                    "slurmd.out")
        self._wait(lambda: self.run("sinfo", "-h", "-o", "%t", check=False).strip() == "idle", 60,
                   "slurmd (node idle)")
        return self

    def _wait(self, cond, timeout, what):
        until = time.time() + timeout
        while time.time() < until:
            for p in self.procs:
                if p.poll() is not None:
                    self.dump()
                    raise RuntimeError("%s exited (%d) while starting %s" % (p.args[0],
                                                                             p.returncode, what))
            try:
                if cond():
                    return
            except Exception:
                pass
            time.sleep(0.2)
        self.dump()
        raise RuntimeError("%s did not come up within %d s" % (what, timeout))

    def dump(self):
        for log in ("slurmctld.log", "slurmd.log", "munged.log", "slurmctld.out", "slurmd.out",
                    "munged.out"):
            p = os.path.join(self.dir, log)
            if os.path.exists(p):
                print("---- %s (last lines)" % log)
                print("".join(open(p, errors="replace").readlines()[-25:]))

    def stop(self):
        # slurmd first (it ends the job steps it runs), then the controller, then munged
        for p in reversed(self.procs):
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(15)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait(5)
        self.procs = []

    def __enter__(self):
        try:
            return self.start()
        except BaseException:
            self.stop()
            raise

    def __exit__(self, *exc):
        self.stop()
        if exc[0] is None:
            shutil.rmtree(self.dir, ignore_errors=True)
        else:
            print("slurm fixture kept: " + self.dir)
            self.dump()
        return False
