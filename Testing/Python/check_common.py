"""Pieces the end-to-end checks share: a command that must exit with a given code (check_surfaces.py,
check_train_manifest.py), and the one list of failed checks every check script ends with (those two, the
FE checks through fe_solvers, the inference checks through infer_check_common): each failure printed as
it is found, then the count and exit code 1, or "all checks passed" and 0."""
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


class Failures(list):
    """The failed checks of one check script."""

    def fail(self, what):
        """Records what and prints it as "FAIL: what"."""
        self.append(what)
        print("FAIL:", what, flush=True)

    def check(self, cond, what, known=False):
        """Records and prints what unless cond; known=True prints it as a known failure and records nothing."""
        if not cond:
            if known:
                print("KNOWN FAILURE:", what.splitlines()[0])
            else:
                self.fail(what)
        return cond

    def exit_code(self):
        """Prints how many checks failed (or that all passed) and returns the script's exit code."""
        if self:
            print(f"{len(self)} check(s) failed")
            return 1
        print("all checks passed")
        return 0
