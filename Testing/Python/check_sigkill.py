#!/usr/bin/python3
"""SIGKILL `avm fit` and `avm export` at random moments and check the output path holds the
old file or the complete new one, never a partial file, and that the only other thing a
killed run may leave is a temporary file named .avm-tmp-<pid>-... (which no reader takes
for an output: it starts with a dot and does not end in the output's name only).
usage: check_sigkill.py AVM [KILLS_PER_COMMAND]
"""
import filecmp
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time

AVM = sys.argv[1]
KILLS = int(sys.argv[2]) if len(sys.argv) > 2 else 5
TEMP = re.compile(r"^\.avm-tmp-\d+-[0-9a-z]+-")
rng = random.Random(8)
tmp = tempfile.mkdtemp(prefix="avm-sigkill-")
failures = []
OLD = b"old content: a previous run's output\n"


def sh(*args):
    subprocess.run([AVM] + list(args), check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


sh("synth", "--count", "1", "--no-ct", "--triangles", "2000", "--out", os.path.join(tmp, "cohort"))
case = os.path.join(tmp, "cohort", "case_0000")


def timed(args, out):
    t = time.monotonic()
    subprocess.run([AVM] + args, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.monotonic() - t


def check_killed(label, args, out_name, reference, duration):
    for k in range(KILLS):
        d = os.path.join(tmp, "%s%d" % (label, k))
        os.mkdir(d)
        out = os.path.join(d, out_name)
        with open(out, "wb") as f:
            f.write(OLD)
        # Half the kills anywhere in the run, half in its last third (where the writing is).
        delay = duration * (rng.uniform(0.0, 1.0) if k % 2 == 0 else rng.uniform(0.66, 1.05))
        p = subprocess.Popen([AVM] + [a.replace("OUT", out) for a in args], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
        time.sleep(delay)
        p.kill()
        p.wait()
        with open(out, "rb") as f:
            data = f.read()
        state = "old" if data == OLD else ("new" if filecmp.cmp(out, reference, shallow=False) else "PARTIAL")
        others = sorted(set(os.listdir(d)) - {out_name, out_name + ".jsonl"})
        strays = [o for o in others if not TEMP.match(o)]
        print("%s kill %d after %.2f s (exit %s): output %s, temporary files left: %d" %
              (label, k, delay, p.returncode, state, len(others) - len(strays)))
        if state == "PARTIAL":
            failures.append("%s: killed after %.2f s, %s is neither the old nor the complete new file" % (label, delay, out))
        if strays:
            failures.append("%s: killed after %.2f s left unexpected files: %s" % (label, delay, ", ".join(strays)))


# Reference outputs of complete runs (the fit and the export are deterministic).
ref_mesh = os.path.join(tmp, "ref_fit.vtp")
t_fit = timed(["fit", "--case", case, "--out", ref_mesh, "--log", os.path.join(tmp, "ref_fit.jsonl"), "--quiet"], ref_mesh)
ref_inp = os.path.join(tmp, "ref_shell.inp")
t_export = timed(["export", "--mesh", ref_mesh, "--format", "inp", "--out", ref_inp], ref_inp)
print("complete runs: fit %.2f s, export %.2f s" % (t_fit, t_export))
check_killed("fit", ["fit", "--case", case, "--out", "OUT", "--log", "OUT.jsonl", "--quiet"], "fitted.vtp", ref_mesh,
             t_fit)
check_killed("export", ["export", "--mesh", ref_mesh, "--format", "inp", "--out", "OUT"], "valve.inp", ref_inp,
             t_export)
shutil.rmtree(tmp, ignore_errors=True)
for f in failures:
    print("FAIL", f)
sys.exit(1 if failures else 0)
