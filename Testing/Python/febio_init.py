"""FEBio's initialisation of a .feb, without the solve: the FE checks' proof that FEBio accepts a mesh.

FEBio checks every element's Jacobian at its integration points when it initialises the model
("Negative jacobian detected during mesh initialization", exit 1). A copy of the file with
<time_steps>0</time_steps> is read and initialised, then terminates normally without assembling a
stiffness matrix (seconds even for the 29.5k-node default solid, which the skyline solver of the
project's FEBio build does not solve in minutes). A deliberately inverted hex in such a copy is
refused (tried on FEBio 4.11).

  executable(argv_index) -> path of febio4 (argument argv_index when given and executable, else PATH) or None
  initialises(febio, feb_path) -> (True, "") or (False, the log's error lines)
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile


def executable(argv_index=None):
    if argv_index is not None and len(sys.argv) > argv_index and sys.argv[argv_index] and \
            os.access(sys.argv[argv_index], os.X_OK):
        return sys.argv[argv_index]
    return shutil.which("febio4")


def initialises(febio, feb_path, timeout=300):
    with open(feb_path) as f:
        text = f.read()
    text, n = re.subn(r"<time_steps>\d+</time_steps>", "<time_steps>0</time_steps>", text, count=1)
    if n != 1:
        return False, f"{feb_path}: no <time_steps> in <Control>"
    with tempfile.TemporaryDirectory(prefix="avm-febio-init-") as tmp:
        copy = os.path.join(tmp, "init.feb")
        with open(copy, "w") as f:
            f.write(text)
        try:
            p = subprocess.run([febio, "-i", "init.feb", "-silent"], cwd=tmp, capture_output=True, text=True,
                               timeout=timeout)
        except subprocess.TimeoutExpired:
            return False, f"FEBio did not initialise {feb_path} in {timeout} s"
        log_path = os.path.join(tmp, "init.log")
        log = open(log_path, errors="replace").read() if os.path.exists(log_path) else ""
    if p.returncode == 0 and "N O R M A L   T E R M I N A T I O N" in log and "Negative jacobian" not in log:
        return True, ""
    errors = [line.strip(" *") for line in log.splitlines() if "ERROR" in line or "Negative jacobian" in line]
    return False, f"FEBio exit {p.returncode}: " + " | ".join(errors[:6] or [log[-400:]])
