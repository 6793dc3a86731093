"""Pieces the network benchmarks share (bench_unetdisp.py, bench_unetgcn.py, bench_generalisation.py,
bench_refine.py): the evaluated regions and landmarks, a child process timed by wait4, the run's
commit, time and load for a results file, the cases a CT benchmark takes from a cohort, a prediction
evaluated against its ground truth, and the accuracy tables in the paper's Tables 1-2 layout."""
import json
import os
import statistics
import subprocess
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))

REGIONS = ["leaflet0", "leaflet1", "leaflet2", "wall", "whole"]
LANDMARKS = ["H0", "H1", "H2", "C01", "C12", "C20"]


def run_waited(cmd):
    """Runs cmd to its end; returns (exit code, stdout, stderr, peak RSS in MB, CPU seconds user + sys)
    of that child alone (wait4's resource usage). Its output must fit the pipes (a few lines)."""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _, status, ru = os.wait4(p.pid, 0)
    out, err = p.stdout.read(), p.stderr.read()
    return (status >> 8), out, err, ru.ru_maxrss / 1024.0, ru.ru_utime + ru.ru_stime


def run_start():
    """(load average at the start, start time as "YYYY-MM-DD HH:MM UTC", short commit of this checkout): what a
    results file says of the run it comes from."""
    load_start = os.getloadavg()
    t_start = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True).stdout.strip()
    return load_start, t_start, commit


def ct_cases(fam, work, n):
    """The first n cases a CT benchmark runs on family fam's WORK (cohort/case_XXXX with ct.nii.gz and
    truth.json, gt/case_XXXX.vtk the ground-truth fit): of the trained family ("1") its test split, of any
    other family (never trained on) all its cases; a case without its CT or ground truth is left out."""
    cohort = os.path.join(work, "cohort")
    allc = sorted(c for c in os.listdir(cohort) if c.startswith("case_") and
                  os.path.exists(os.path.join(work, "gt", c + ".vtk")) and
                  os.path.exists(os.path.join(cohort, c, "ct.nii.gz")))
    test = [c for c in allc if json.load(open(os.path.join(cohort, c, "truth.json"))).get("split") == "test"]
    return ((test or allc) if fam == "1" else allc)[:n]


def summary(rows, key):
    """(median, mean, min, max, count) of rows' values of key, leaving out rows without it; None when none has it."""
    v = [r[key] for r in rows if r.get(key) is not None]
    return (statistics.median(v), statistics.mean(v), min(v), max(v), len(v)) if v else None


def evaluate_prediction(avm, pred, gtp, tmp):
    """`avm evaluate` of the predicted mesh pred against the ground truth gtp (same template, so nodes
    correspond), as row fields: <region>_appd, _chamfer, _hausdorff for every region, lm_<name> for every
    landmark. Raises when avm evaluate fails."""
    ev = os.path.join(tmp, "ev.json")
    subprocess.run([avm, "evaluate", "--mesh", pred, "--reference", gtp, "--json", ev, "--quiet"],
                   check=True, capture_output=True)
    j = json.load(open(ev))
    row = {}
    for r in REGIONS:
        for k in ("appd", "chamfer", "hausdorff"):
            row["%s_%s" % (r, k)] = j["regions"][r][k]
    for lm in LANDMARKS:
        row["lm_" + lm] = j["landmarks"][lm]["error"]
    return row


def region_medians(rows):
    """One Markdown cell per region: the medians over rows of its APPD / Chamfer / Hausdorff ("%.2f / %.2f / %.2f")."""
    return " | ".join("%.2f / %.2f / %.2f" % tuple(statistics.median([r["%s_%s" % (reg, k)] for r in rows])
                                                   for k in ("appd", "chamfer", "hausdorff")) for reg in REGIONS)


def landmark_medians(rows):
    """One Markdown cell per landmark: the median over rows of its error ("%.2f")."""
    return " | ".join("%.2f" % statistics.median([r["lm_" + lm] for r in rows]) for lm in LANDMARKS)


def report_tail(rows, label, notes):
    """The last lines of a report: its failed runs (each row's family, case, variant and row[label]) and the
    Markdown file notes under Notes (when given and present)."""
    L = []
    bad = [r for r in rows if not r["ok"]]
    if bad:
        L += ["\n## Failed runs\n"] + ["- family %s %s %s %s: %s" % (r["family"], r["case"], r["variant"], r[label],
                                                                    r.get("error", "")) for r in bad]
    if notes and os.path.exists(notes):
        L += ["\n## Notes\n", open(notes).read()]
    return L


def ms(v):
    """Mean and sample standard deviation (0 for one value) as "%.3f" strings."""
    return "%.3f" % statistics.mean(v), "%.3f" % (statistics.stdev(v) if len(v) > 1 else 0.0)


def accuracy_tables(rows):
    """Markdown lines of Table 1 (APPD, Chamfer, Hausdorff per region) and Table 2 (landmark errors),
    mean and std over rows, each row an `avm evaluate --json` report."""
    L = ["## Table 1 layout: surface accuracy (mm), mean and std over the test cases\n",
         "| Region | metric | mean | std |", "|---|---|---|---|"]
    for r in REGIONS:
        for key, name in (("appd", "APPD"), ("chamfer", "Chamfer"), ("hausdorff", "HD")):
            m, s = ms([j["regions"][r][key] for j in rows])
            L.append("| %s | %s | %s | %s |" % (r, name, m, s))
    L += ["\n## Table 2 layout: landmark errors (mm)\n", "| Landmark | mean | std |", "|---|---|---|"]
    for lm in LANDMARKS:
        m, s = ms([j["landmarks"][lm]["error"] for j in rows])
        L.append("| Landmark-%s | %s | %s |" % (lm, m, s))
    return L
