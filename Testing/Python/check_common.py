"""Pieces the end-to-end checks share (check_surfaces.py, check_train_manifest.py): a command that must
exit with a given code, and the checks' ending (every failure listed, exit code 1; otherwise "all checks
passed", 0)."""
import subprocess
import sys


def run(cmd, expect=0, **kw):
    """Runs cmd (a list) to its end, capturing its output as text; returns the CompletedProcess. When its
    exit code is not expect, the check stops here (sys.exit) with the command, its code and the last
    3000 characters of its stdout and stderr. Keyword arguments go to subprocess.run."""
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if r.returncode != expect:
        sys.exit("FAIL: %s exited %d (expected %d)\n%s\n%s" % (" ".join(cmd), r.returncode, expect, r.stdout[-3000:],
                                                                r.stderr[-3000:]))
    return r


def finish(failures):
    """The exit code of a check that collected failures (strings): each printed as "FAIL: ...", then 1;
    "all checks passed" and 0 when there are none."""
    if failures:
        print("\n".join("FAIL: " + f for f in failures))
        return 1
    print("all checks passed")
    return 0
