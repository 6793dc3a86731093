"""Pieces the network benchmarks share (bench_unetdisp.py, bench_unetgcn.py, bench_generalisation.py):
the evaluated regions and landmarks, a child process timed by wait4, and the accuracy tables in
the paper's Tables 1-2 layout."""
import os
import statistics
import subprocess

REGIONS = ["leaflet0", "leaflet1", "leaflet2", "wall", "whole"]
LANDMARKS = ["H0", "H1", "H2", "C01", "C12", "C20"]


def run_waited(cmd):
    """Runs cmd to its end; returns (exit code, stdout, stderr, peak RSS in MB, CPU seconds user + sys)
    of that child alone (wait4's resource usage). Its output must fit the pipes (a few lines)."""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _, status, ru = os.wait4(p.pid, 0)
    out, err = p.stdout.read(), p.stderr.read()
    return (status >> 8), out, err, ru.ru_maxrss / 1024.0, ru.ru_utime + ru.ru_stime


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
