#!/usr/bin/python3
"""A throw-away single-node Slurm cluster on localhost (Debian's slurm-wlm + munge), for the
batch test and benchmark: munged with its own key and socket, slurmctld and slurmd with a
generated slurm.conf, all state, spool, logs and pid files in one temporary folder.

    with SlurmCluster() as cluster:   # raises SlurmUnavailable when it cannot start
        subprocess.run(["sbatch", ...], env=cluster.env)

Daemons are ended by their own pids on exit; the folder is removed.
"""
import os
import shutil
import socket
import subprocess
import tempfile
import time


class SlurmUnavailable(Exception):
    pass


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class SlurmCluster:
    def __init__(self, cpus=2, memory_mb=2000):
        self.cpus, self.memory_mb = cpus, memory_mb
        self.dir = None
        self.pids = []

    def _need(self, *programs):
        missing = [p for p in programs if not shutil.which(p)]
        if missing:
            raise SlurmUnavailable("not installed: %s (apt-get install slurm-wlm munge)" % " ".join(missing))

    def _wait(self, what, predicate, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return
            time.sleep(0.2)
        raise SlurmUnavailable("%s did not come up within %d s:\n%s" % (what, timeout, self.logs()))

    def logs(self):
        out = []
        for name in ("munged.log", "slurmctld.log", "slurmd.log"):
            path = os.path.join(self.dir, name)
            if os.path.exists(path):
                lines = open(path, errors="replace").read().splitlines()[-8:]
                out.append("--- %s\n%s" % (name, "\n".join(lines)))
        return "\n".join(out)

    def __enter__(self):
        self._need("munged", "slurmctld", "slurmd", "sbatch", "squeue", "sinfo")
        if os.geteuid() != 0:
            raise SlurmUnavailable("slurmd needs root to start job steps; running as uid %d" % os.geteuid())
        self.dir = tempfile.mkdtemp(prefix="avm-slurm-")
        d = self.dir
        try:
            os.chmod(d, 0o755)  # munged insists that its socket folder is reachable by all
            for sub in ("state", "spool"):
                os.mkdir(os.path.join(d, sub))
            key = os.path.join(d, "munge.key")
            with open(key, "wb") as f:
                f.write(os.urandom(1024))
            os.chmod(key, 0o600)
            self.socket = os.path.join(d, "munge.socket")
            subprocess.run(["munged", "--key-file=" + key, "--socket=" + self.socket,
                            "--pid-file=" + os.path.join(d, "munged.pid"), "--log-file=" + os.path.join(d, "munged.log"),
                            "--seed-file=" + os.path.join(d, "munged.seed")],
                           check=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=30)
            self._track("munged.pid")
            self.conf = os.path.join(d, "slurm.conf")
            with open(self.conf, "w") as f:
                f.write("""ClusterName=avmtest
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
SlurmctldPort={ctld_port}
SlurmdPort={slurmd_port}
AuthType=auth/munge
AuthInfo=socket={socket}
CredType=cred/munge
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
SlurmctldLogFile={d}/slurmctld.log
SlurmdLogFile={d}/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SlurmdParameters=config_overrides
MinJobAge=30
NodeName=localhost NodeAddr=127.0.0.1 CPUs={cpus} RealMemory={mem} State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
""".format(ctld_port=_free_port(), slurmd_port=_free_port(), socket=self.socket, d=d, cpus=self.cpus,
                   mem=self.memory_mb))
            self.env = dict(os.environ, SLURM_CONF=self.conf)
            for argv, pid in ((["slurmctld", "-f", self.conf], "slurmctld.pid"),
                              (["slurmd", "-f", self.conf, "-N", "localhost"], "slurmd.pid")):
                r = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=30)
                if r.returncode != 0:
                    raise SlurmUnavailable("%s failed (%d): %s\n%s" % (argv[0], r.returncode, r.stdout, self.logs()))
                self._wait(argv[0] + " pid file", lambda: os.path.exists(os.path.join(d, pid)), 20)
                self._track(pid)

            def idle():
                r = subprocess.run(["sinfo", "-h", "-o", "%T"], env=self.env, stdout=subprocess.PIPE,
                                   stderr=subprocess.DEVNULL, text=True)
                return r.returncode == 0 and r.stdout.strip().startswith("idle")
            self._wait("the localhost node (sinfo: idle)", idle, 40)
        except SlurmUnavailable:
            self.__exit__(None, None, None)
            raise
        except (subprocess.SubprocessError, OSError) as e:
            log = self.logs() if self.dir else ""
            self.__exit__(None, None, None)
            raise SlurmUnavailable("%s\n%s" % (e, log))
        return self

    def _track(self, pid_file):
        path = os.path.join(self.dir, pid_file)
        end = time.monotonic() + 10
        while time.monotonic() < end:
            try:
                self.pids.append(int(open(path).read().split()[0]))
                return
            except (OSError, ValueError, IndexError):
                time.sleep(0.1)

    def __exit__(self, *exc):
        for pid in reversed(self.pids):  # slurmd, slurmctld, then munged: only what we started
            try:
                os.kill(pid, 15)
            except ProcessLookupError:
                pass
        end = time.monotonic() + 10
        for pid in self.pids:
            while time.monotonic() < end:
                try:
                    os.kill(pid, 0)
                    time.sleep(0.1)
                except ProcessLookupError:
                    break
            else:
                try:
                    os.kill(pid, 9)
                except ProcessLookupError:
                    pass
        self.pids = []
        if self.dir:
            shutil.rmtree(self.dir, ignore_errors=True)
            self.dir = None
        return False
