"""Shared fixture pieces of the two `avm infer` vs PyTorch checks (UNet-Disp and UNet-GCN):
the pass/fail log, running the binary, the small oblique CT, and the refusal check."""
import os
import subprocess
import sys

import numpy as np

from check_common import Failures

HERE = os.path.dirname(os.path.abspath(__file__))
TRAINING = os.path.join(HERE, "..", "..", "Resources", "Training")
if TRAINING not in sys.path:
    sys.path.insert(0, TRAINING)


class Checks:
    """Prints one ok/FAIL line per check and exits non-zero at the end if any failed."""

    def __init__(self, avm):
        self.avm = avm
        self.failed = Failures()

    def check(self, cond, what):
        if cond:
            print("ok   " + what, flush=True)
        else:
            self.failed.fail(what)

    def run(self, *args):
        return subprocess.run([self.avm, *args], capture_output=True, text=True)

    def refused(self, ct, templ, model_path, needles, what, out_dir):
        """`avm infer` with MODEL_PATH must exit 1 with one stderr line holding every needle,
        and leave no output file."""
        o = os.path.join(out_dir, "refused.vtk")
        r = self.run("infer", "--ct", ct, "--model", model_path, "--template", templ, "--out", o)
        msg = r.stderr.strip()
        ok = r.returncode == 1 and all(s in msg for s in needles) and not os.path.exists(o) and \
            len(msg.splitlines()) == 1
        self.check(ok, "%s refused (exit %d): %s" % (what, r.returncode, msg[:260]))

    def finish(self):
        """Ends the check: the summary (check_common.Failures), and exit 1 if any check failed."""
        if self.failed.exit_code():
            sys.exit(1)


def write_oblique_ct(d, rng):
    """A small CT (smooth blob + noise) whose RAS sform has flips and unequal spacing, so the
    LPS mapping is exercised; returns its path."""
    import nibabel as nib
    shape = (44, 40, 36)
    g = np.stack(np.meshgrid(*[np.arange(s) for s in shape], indexing="ij"), -1).astype(np.float64)
    blob = 900 * np.exp(-((g - np.array([25, 18, 17])) ** 2 / np.array([60, 40, 30])).sum(-1))
    hu = (blob - 200 + rng.normal(0, 80, size=shape)).astype(np.int16)
    aff = np.array([[-1.3, 0, 0, 40.0], [0, 1.1, 0, -20.0], [0, 0, 1.6, -35.5], [0, 0, 0, 1]])
    im = nib.Nifti1Image(hu, aff)
    im.set_sform(aff, 1)
    im.set_qform(aff, 1)
    ct = os.path.join(d, "ct.nii.gz")
    nib.save(im, ct)
    return ct
