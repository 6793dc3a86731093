#!/usr/bin/python3
"""`avm batch` with the local executor on a small generated cohort (2 fitted cases + a broken one):
2 workers; the broken case fails with its error and does not stop the others; per-case logs,
case.json, done-markers; the report's numbers equal the evaluate JSON (mean, sample std); a rerun
skips everything; touching one case's input reruns exactly that case's stale steps; a manifest
error names the file and line.
usage: check_batch_local.py AVM
"""
import csv
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

AVM = os.path.abspath(sys.argv[1])
failures = []


def check(cond, msg):
    print(("ok   " if cond else "FAIL ") + msg)
    if not cond:
        failures.append(msg)


def batch(*extra, manifest=None):
    r = subprocess.run([AVM, "batch", "--manifest", manifest or MANIFEST, "--out", OUT] + list(extra),
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=600)
    return r


def mtimes(case):
    d = os.path.join(OUT, "cases", case)
    return {f: os.stat(os.path.join(d, f)).st_mtime_ns for f in os.listdir(d) if not f.endswith(".txt")}


tmp = tempfile.mkdtemp(prefix="avm-batch-local-")
try:
    subprocess.run([AVM, "synth", "--count", "2", "--seed", "3", "--no-ct", "--triangles", "4000", "--out",
                    os.path.join(tmp, "cohort")], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    MANIFEST, OUT = os.path.join(tmp, "cohort.csv"), os.path.join(tmp, "out")
    with open(MANIFEST, "w") as f:
        f.write("# a comment line\ncase_id,split,case_dir\na,train,cohort/case_0000\n\"b\",test,cohort/case_0001\n"
                "broken,test,cohort/nowhere\n")
    steps = ["--steps", "fit,evaluate,export", "--jobs", "2"]
    r = batch(*steps)
    print(r.stderr)
    check(r.returncode == 1, "exit 1 when a case failed (got %d)" % r.returncode)
    rows = {row["case_id"]: row for row in csv.DictReader(open(os.path.join(OUT, "report.csv")))}
    check(rows.get("a", {}).get("status") == "ok" and rows.get("b", {}).get("status") == "ok", "cases a and b ok")
    check(rows.get("broken", {}).get("status") == "failed" and "nowhere" in rows["broken"]["error"],
          "broken case failed, its error names the folder: %r" % rows.get("broken", {}).get("error"))
    check("failed: broken:" in r.stderr, "the failure is listed on stderr")
    for c in ("a", "b"):
        d = os.path.join(OUT, "cases", c)
        for f in ("fit.vtp", "fit.log.jsonl", "fit.eval.json", "fit.inp", "log.txt", "case.json", "fit.done.json",
                  "evaluate-fit.done.json", "export.done.json"):
            check(os.path.isfile(os.path.join(d, f)), "%s/%s exists" % (c, f))
        check("--- step fit: ok" in open(os.path.join(d, "log.txt")).read(), "%s/log.txt records the fit step" % c)
    chamfers = [json.load(open(os.path.join(OUT, "cases", c, "fit.eval.json")))["regions"]["whole"]["chamfer"]
                for c in ("a", "b")]
    summary = {row["metric"]: row for row in csv.DictReader(open(os.path.join(OUT, "summary.csv")))}
    s = summary.get("fit.whole.chamfer", {})
    mean = sum(chamfers) / 2
    std = math.sqrt(sum((x - mean) ** 2 for x in chamfers) / 1)
    check(s.get("n") == "2" and abs(float(s["mean"]) - mean) < 1e-5 * mean and abs(float(s["std"]) - std) < 1e-4 * mean,
          "summary fit.whole.chamfer: n 2, mean %.6g, std %.6g (got %s)" % (mean, std, s))
    md = open(os.path.join(OUT, "report.md")).read()
    check("2 ok, 1 failed" in md and "fit.whole.hausdorff" in md, "report.md has the counts and the metrics")

    # Resume: nothing to do for a and b.
    before = {c: mtimes(c) for c in ("a", "b")}
    r = batch(*steps)
    check("2 up to date, 1 to run" in r.stderr, "rerun: 2 up to date, 1 to run")
    check(all(mtimes(c) == before[c] for c in ("a", "b")), "rerun rewrote nothing of a and b")
    # A newer input reruns that case's steps, and only that case.
    time.sleep(0.05)
    os.utime(os.path.join(tmp, "cohort", "case_0001", "landmarks.mrk.json"))
    r = batch(*steps)
    after = {c: mtimes(c) for c in ("a", "b")}
    check(after["a"] == before["a"], "touching b's input leaves a untouched")
    check(after["b"]["fit.vtp"] > before["b"]["fit.vtp"] and after["b"]["fit.eval.json"] > before["b"]["fit.eval.json"],
          "touching b's input reruns b's fit and evaluate")
    # Manifest errors name the file and line.
    bad = os.path.join(tmp, "bad.csv")
    with open(bad, "w") as f:
        f.write("case_id,case_dir\nx,cohort/case_0000\nx,cohort/case_0001\n")
    r = batch(*steps, manifest=bad)
    check(r.returncode != 0 and "bad.csv:3" in r.stderr and "twice" in r.stderr,
          "duplicate case_id refused with file:line: %s" % r.stderr.strip())
finally:
    shutil.rmtree(tmp, ignore_errors=True)

if failures:
    print("%d failure(s)" % len(failures))
    sys.exit(1)
print("local batch checks passed")
