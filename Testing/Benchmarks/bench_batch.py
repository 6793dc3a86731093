#!/usr/bin/python3
"""Benchmark of `avm batch`: throughput (cases per minute) of fit,evaluate,export on N generated
cases with the local executor (1 and 2 workers), and the per-case overhead of the Slurm executor
(single-node cluster on localhost, 1 CPU so tasks run one at a time like 1 local worker; and
2 CPUs vs 2 local workers). Each run starts from an empty output folder. Besides the wall time,
the sum of the steps' own times (case.json) separates the work from the orchestration.
Writes a Markdown table to stdout (and to RESULTS if given).
usage: bench_batch.py AVM [CASES] [RESULTS.md]
"""
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "Python"))
from slurm_cluster import SlurmCluster, SlurmUnavailable  # noqa: E402

AVM = os.path.abspath(sys.argv[1])
CASES = int(sys.argv[2]) if len(sys.argv) > 2 else 6
RESULTS = sys.argv[3] if len(sys.argv) > 3 else None
# AVM_BENCH_STEPS=evaluate,export: the cheap steps on the shipped template (no fit), where the
# executors' own overhead is a larger share of the time.
STEPS = os.environ.get("AVM_BENCH_STEPS", "fit,evaluate,export")
TEMPLATE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "Resources", "Templates",
                        "avm_template_default.vtp")


def load():
    return open("/proc/loadavg").read().split()[:3]


def run(label, manifest, root, extra, env=None):
    out = os.path.join(root, "out-" + label.replace(" ", "-"))
    shutil.rmtree(out, ignore_errors=True)
    before = load()
    t = time.monotonic()
    r = subprocess.run([AVM, "batch", "--manifest", manifest, "--steps", STEPS, "--out", out] + extra,
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    wall = time.monotonic() - t
    after = load()
    if r.returncode != 0:
        sys.exit("%s failed (%d):\n%s" % (label, r.returncode, r.stderr))
    steps = 0.0
    for c in os.listdir(os.path.join(out, "cases")):
        case = json.load(open(os.path.join(out, "cases", c, "case.json")))
        steps += sum(s.get("seconds", 0.0) for s in case["steps"])
    row = {"label": label, "wall": wall, "steps": steps, "before": before, "after": after}
    print("%-28s wall %6.1f s, steps %6.1f s, load %s -> %s" % (label, wall, steps, "/".join(before),
                                                                 "/".join(after)), file=sys.stderr)
    return row


root = tempfile.mkdtemp(prefix="avm-bench-batch-")
try:
    cohort = os.path.join(root, "cohort")
    subprocess.run([AVM, "synth", "--count", str(CASES), "--seed", "7", "--no-ct", "--out", cohort], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    manifest = os.path.join(cohort, "manifest.csv")  # synth's own (case,split,dir)
    if "fit" not in STEPS and "infer" not in STEPS:
        manifest = os.path.join(root, "template.csv")
        with open(manifest, "w") as f:
            f.write("case_id,case_dir,mesh\n")
            for i in range(CASES):
                f.write("case_%04d,cohort/case_%04d,%s\n" % (i, i, os.path.abspath(TEMPLATE)))
    rows = [run("local, 1 worker", manifest, root, ["--jobs", "1"]),
            run("local, 2 workers", manifest, root, ["--jobs", "2"])]
    slurm_note = ""
    for cpus in (1, 2):
        try:
            with SlurmCluster(cpus=cpus) as cluster:
                rows.append(run("slurm, %d CPU node" % cpus, manifest, root,
                                ["--executor", "slurm", "--poll", "0.5", "--mem", "500M"], env=cluster.env))
        except SlurmUnavailable as e:
            slurm_note = "Slurm could not start: %s" % str(e).splitlines()[0]
finally:
    shutil.rmtree(root, ignore_errors=True)

lines = ["| run | wall s | cases/min | wall s per case | sum of step times s | orchestration s (wall - steps, 1-worker runs) | load avg before | load avg after |",
         "|---|---:|---:|---:|---:|---:|---|---|"]
for r in rows:
    serial = "1 worker" in r["label"] or "1 CPU" in r["label"]
    lines.append("| %s | %.1f | %.2f | %.2f | %.1f | %s | %s | %s |" % (
        r["label"], r["wall"], 60.0 * CASES / r["wall"], r["wall"] / CASES, r["steps"],
        "%.1f" % (r["wall"] - r["steps"]) if serial else "-", " ".join(r["before"]), " ".join(r["after"])))
by = {r["label"]: r for r in rows}
if "slurm, 1 CPU node" in by:
    a, b = by["local, 1 worker"], by["slurm, 1 CPU node"]
    lines.append("")
    lines.append("Slurm vs local, one case at a time: wall %+.2f s per case; orchestration (wall - steps) %+.2f s "
                 "per case." % ((b["wall"] - a["wall"]) / CASES, ((b["wall"] - b["steps"]) - (a["wall"] - a["steps"])) / CASES))
if "slurm, 2 CPU node" in by:
    a, b = by["local, 2 workers"], by["slurm, 2 CPU node"]
    lines.append("Slurm (2 CPUs) vs local 2 workers: wall %+.2f s per case." % ((b["wall"] - a["wall"]) / CASES))
if slurm_note:
    lines.append(slurm_note)
header = ("%d cases (`avm synth --count %d --seed 7 --no-ct`, default 100k triangles), steps %s%s; %s, nproc %d, %s UTC." %
          (CASES, CASES, STEPS, "" if "fit" in STEPS or "infer" in STEPS else " of the shipped template mesh",
           platform.node(), os.cpu_count(), time.strftime("%Y-%m-%d %H:%M", time.gmtime())))
text = header + "\n\n" + "\n".join(lines) + "\n"
print(text)
if RESULTS:
    with open(RESULTS, "a") as f:
        f.write("\n" + text)
