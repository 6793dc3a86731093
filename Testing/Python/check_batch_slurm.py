#!/usr/bin/python3
"""`avm batch --executor slurm` against a real Slurm: a single-node cluster (slurmctld + slurmd +
munge, Debian's slurm-wlm) started on localhost with a generated configuration (slurm_cluster.py),
a cohort of 3 generated cases plus one broken case submitted as one job array, waited for, and the
report checked: the cases ran as tasks of the submitted array (case.json records
SLURM_ARRAY_JOB_ID/TASK_ID), the broken case is listed with its error, the others are complete,
the sbatch script carries --partition/--time/--mem, a second run resubmits only the failed case,
and --no-wait followed by --report-only gives the same report.
Exit 77 (ctest SKIP) only when the cluster cannot start (not installed, not root, daemons fail).
usage: check_batch_slurm.py AVM RESOURCES_DIR
"""
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from slurm_cluster import SlurmCluster, SlurmUnavailable  # noqa: E402

AVM, RESOURCES = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
TEMPLATE = os.path.join(RESOURCES, "Templates", "avm_template_default.vtp")
failures = []


def check(cond, msg):
    print(("ok   " if cond else "FAIL ") + msg)
    if not cond:
        failures.append(msg)


tmp = tempfile.mkdtemp(prefix="avm-batch-slurm-")
try:
    try:
        cluster = SlurmCluster(cpus=2).__enter__()
    except SlurmUnavailable as e:
        print("SKIP: Slurm cannot start here: %s" % e)
        sys.exit(77)
    try:
        print("single-node Slurm up (SLURM_CONF=%s)" % cluster.conf)
        cohort = os.path.join(tmp, "cohort")
        subprocess.run([AVM, "synth", "--count", "3", "--seed", "21", "--no-ct", "--triangles", "4000", "--out",
                        cohort], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        manifest = os.path.join(tmp, "cohort.csv")
        with open(manifest, "w") as f:  # evaluate + export of the template: the cheapest real steps
            f.write("case_id,case_dir,mesh\n")
            for i in range(3):
                f.write("case_%04d,cohort/case_%04d,%s\n" % (i, i, TEMPLATE))
            f.write("broken,cohort/case_0000,%s\n" % os.path.join(tmp, "missing.vtp"))
        out = os.path.join(tmp, "out")
        cmd = [AVM, "batch", "--manifest", manifest, "--steps", "evaluate,export", "--out", out, "--executor",
               "slurm", "--partition", "debug", "--time", "5", "--mem", "200M", "--poll", "0.5"]
        r = subprocess.run(cmd, env=cluster.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           timeout=150)
        print(r.stderr)
        check(r.returncode == 1, "avm batch exits 1 when a case failed (got %d)" % r.returncode)
        job = open(os.path.join(out, "slurm", "job_id")).read().strip()
        script = open(os.path.join(out, "slurm", "array.sh")).read()
        for line in ("#SBATCH --array=0-3", "#SBATCH --partition=debug", "#SBATCH --time=5", "#SBATCH --mem=200M",
                     "'--index' \"$SLURM_ARRAY_TASK_ID\""):
            check(line in script, "array.sh has %s" % line)
        rows = list(csv.DictReader(open(os.path.join(out, "report.csv"))))
        status = {row["case_id"]: row for row in rows}
        check(sorted(status) == ["broken", "case_0000", "case_0001", "case_0002"], "report.csv lists the 4 cases")
        check(status["broken"]["status"] == "failed" and "missing.vtp" in status["broken"]["error"],
              "the broken case is failed with its error: %r" % status["broken"]["error"])
        for i in range(3):
            cid = "case_%04d" % i
            d = os.path.join(out, "cases", cid)
            case = json.load(open(os.path.join(d, "case.json")))
            check(status[cid]["status"] == "ok" and case["status"] == "ok", "%s ok" % cid)
            check(case.get("slurm_array_job_id") == job and case.get("slurm_array_task_id") == str(i),
                  "%s ran as task %d of array job %s (case.json: %s/%s)" %
                  (cid, i, job, case.get("slurm_array_job_id"), case.get("slurm_array_task_id")))
            ev = json.load(open(os.path.join(d, "mesh.eval.json")))
            chamfer = float(status[cid]["mesh.whole.chamfer"])
            check(abs(chamfer - ev["regions"]["whole"]["chamfer"]) <= 1e-5 * max(1.0, chamfer),
                  "%s: report chamfer %.6g = eval JSON %.6g" % (cid, chamfer, ev["regions"]["whole"]["chamfer"]))
            check(os.path.getsize(os.path.join(d, "mesh.inp")) > 0 and os.path.exists(os.path.join(d, "log.txt")),
                  "%s: mesh.inp and log.txt written" % cid)
            check(os.path.exists(os.path.join(out, "logs", "%d.out" % i)), "Slurm wrote logs/%d.out" % i)
        summary = {row["metric"]: row for row in csv.DictReader(open(os.path.join(out, "summary.csv")))}
        s = summary.get("mesh.whole.chamfer")
        values = [float(status["case_%04d" % i]["mesh.whole.chamfer"]) for i in range(3)]
        mean = sum(values) / 3
        check(s is not None and s["n"] == "3" and abs(float(s["mean"]) - mean) <= 1e-5 * mean,
              "summary.csv: mesh.whole.chamfer n=3 mean %.6g" % mean)
        md = open(os.path.join(out, "report.md")).read()
        check("3 ok, 1 failed" in md and "| broken |" in md, "report.md: counts and the failed case")
        # Resume: the complete cases are not resubmitted; only the broken one is.
        r2 = subprocess.run(cmd, env=cluster.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            timeout=120)
        check("3 up to date, 1 to run" in r2.stderr, "second run: 3 up to date, 1 to run")
        check("#SBATCH --array=3\n" in open(os.path.join(out, "slurm", "array.sh")).read(),
              "second run's array holds only task 3")
        # --no-wait submits and returns; --report-only later gathers the same report.
        out2 = os.path.join(tmp, "out2")
        nowait = [a if a != out else out2 for a in cmd] + ["--no-wait"]
        r3 = subprocess.run(nowait, env=cluster.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            timeout=60)
        job2 = open(os.path.join(out2, "slurm", "job_id")).read().strip()
        check(r3.returncode == 0 and not os.path.exists(os.path.join(out2, "report.csv")),
              "--no-wait: submitted job %s and returned without a report" % job2)
        for _ in range(240):
            q = subprocess.run(["squeue", "-h", "-r", "-j", job2, "-o", "%i"], env=cluster.env,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            if q.returncode != 0 or not q.stdout.strip():
                break
            time.sleep(0.5)
        r4 = subprocess.run([a for a in nowait if a != "--no-wait"] + ["--report-only"], env=cluster.env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=60)
        rows2 = {row["case_id"]: row["status"] for row in csv.DictReader(open(os.path.join(out2, "report.csv")))}
        check(r4.returncode == 1 and rows2 == {"case_0000": "ok", "case_0001": "ok", "case_0002": "ok",
                                               "broken": "failed"},
              "--report-only after the array: %s" % rows2)
    finally:
        cluster.__exit__(None, None, None)
finally:
    shutil.rmtree(tmp, ignore_errors=True)

if failures:
    print("%d failure(s)" % len(failures))
    sys.exit(1)
print("Slurm batch checks passed")
