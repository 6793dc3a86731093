"""What the training scripts (train_unetdisp.py, train_unetgcn.py) share: the timestamped log and
filling WORK from a lab's manifest (avm_manifest.py) before the data are loaded."""
import sys, time

import avm_manifest


def open_log(path):
    """A log(msg) that prints "HH:MM:SS msg" and appends it to the file at path (created)."""
    f = open(path, "a")

    def log(msg):
        line = time.strftime("%H:%M:%S ") + msg
        print(line, flush=True); f.write(line + "\n"); f.flush()
    return log


def prepare_manifest(a, script, log):
    """With --manifest: fill a.work from it (fitting rows that need it with a.avm); a bad manifest
    ends the script with its message, prefixed by the script's name."""
    if not a.manifest:
        return
    try:
        avm_manifest.prepare(a.manifest, a.work, a.avm, seed=a.seed, log=log)
    except avm_manifest.ManifestError as e:
        sys.exit("%s: error: %s" % (script, e))
