#!/usr/bin/python3
"""Summarises the libFuzzer logs that run_fuzzers.sh leaves in <build>/fuzz-out/<name>/log-*.txt:
one row per run (start, seconds, executions, coverage at the start and end, what stopped it)
and a total per harness.
usage: summarize_logs.py [build dir]   (default: build-fuzz next to the source tree)
Seconds are libFuzzer's "Done ... in N second(s)" for a run that reached its time limit, else
the log file's modification time minus the start stamp in its name.
"""
import calendar
import glob
import os
import re
import sys
import time

here = os.path.dirname(os.path.abspath(__file__))
build = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "..", "..", "build-fuzz")
out = os.path.join(build, "fuzz-out")
for name in sorted(os.listdir(out)):
    logs = sorted(glob.glob(os.path.join(out, name, "log-*.txt")))
    if not logs:
        continue
    total_s = total_x = 0
    print("## fuzz_%s" % name)
    print("| start (UTC) | seconds | executions | cov start -> end | features end | corpus end | ended by |")
    print("|---|---|---|---|---|---|---|")
    for log in logs:
        text = open(log, errors="replace").read()
        stamp = re.search(r"log-(\d{8}T\d{6}Z)", log).group(1)
        start = calendar.timegm(time.strptime(stamp, "%Y%m%dT%H%M%SZ"))
        secs = int(os.path.getmtime(log) - start)
        done = re.search(r"^Done \d+ runs in (\d+) second", text, re.M)
        if done:  # libFuzzer's own count, without the seed set-up before it
            secs = int(done.group(1))
        m = re.search(r"stat::number_of_executed_units:\s*(\d+)", text)
        execs = int(m.group(1)) if m else 0
        covs = re.findall(r"^#\d+\s+\w+\s+cov: (\d+) ft: (\d+) corp: (\d+)", text, re.M)
        cov0 = covs[0][0] if covs else "?"
        cov1, ft1, corp1 = covs[-1] if covs else ("?", "?", "?")
        if re.search(r"^Done \d+ runs", text, re.M):
            end = "time limit (clean)"
        else:
            art = re.search(r"Test unit written to \S*/((crash|oom|leak|timeout|slow-unit)-\w+)", text)
            kind = re.search(r"ERROR: (AddressSanitizer: [\w-]+|LeakSanitizer|libFuzzer: [\w-]+)", text)
            end = "%s (%s)" % (kind.group(1) if kind else "stopped", art.group(1)[:20] if art else "no artifact")
        total_s += secs
        total_x += execs
        print("| %s | %d | %d | %s -> %s | %s | %s | %s |" % (stamp, secs, execs, cov0, cov1, ft1, corp1, end))
    print("\nTotal: %d runs, %d s, %d executions\n" % (len(logs), total_s, total_x))
