#!/usr/bin/python3
"""avm infer's --refine-iterations: a value outside 1..20 or not an integer is a usage error (exit 2,
one line on stderr naming the option and the value, no output written), before any file is read; a
value inside the range is taken (the run then fails on the missing CT instead: exit 1, naming it).
usage: check_infer_options.py AVM
"""
import os
import subprocess
import sys
import tempfile

AVM = sys.argv[1]
failures = []


def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what)
    if not ok:
        failures.append(what)


tmp = tempfile.mkdtemp(prefix="avm-infer-options-")
ct = os.path.join(tmp, "missing_ct.nii.gz")  # never created: a refused option must not get as far as the CT
out = os.path.join(tmp, "mesh.vtk")
for value in ["0", "21", "-1", "100", "abc", "3x", "1.5", "", " 3", "0x3", "99999999999999999999"]:
    r = subprocess.run([AVM, "infer", "--ct", ct, "--out", out, "--refine", "--refine-iterations", value],
                       capture_output=True, text=True, timeout=60)
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    check(r.returncode == 2, "--refine-iterations %r: exit %d (want 2)" % (value, r.returncode))
    check(len(lines) == 1 and "--refine-iterations" in lines[0] and "1..20" in lines[0],
          "--refine-iterations %r: one stderr line naming the option and its range: %r" % (value, r.stderr.strip()))
    check(value == "" or value.strip() in lines[0] if lines else False,
          "--refine-iterations %r: the message quotes the value" % value)
    check(not os.path.exists(out) and os.listdir(tmp) == [], "--refine-iterations %r: nothing written" % value)
# the option without a value at all
r = subprocess.run([AVM, "infer", "--ct", ct, "--out", out, "--refine-iterations"], capture_output=True, text=True, timeout=60)
check(r.returncode == 2 and "--refine-iterations" in r.stderr, "--refine-iterations without a value: exit %d, %r"
      % (r.returncode, r.stderr.strip()))
# values in range are accepted: the command goes on and fails on the CT (exit 1, naming the file)
for value in ["1", "20", "3"]:
    r = subprocess.run([AVM, "infer", "--ct", ct, "--out", out, "--refine", "--refine-iterations", value],
                       capture_output=True, text=True, timeout=120)
    check(r.returncode == 1 and "missing_ct.nii.gz" in r.stderr and "--refine-iterations" not in r.stderr,
          "--refine-iterations %s accepted (exit %d on the missing CT: %r)" % (value, r.returncode, r.stderr.strip()[-200:]))
check(os.listdir(tmp) == [], "nothing written by any run")
os.rmdir(tmp)
print("%d failure(s)" % len(failures))
sys.exit(1 if failures else 0)
