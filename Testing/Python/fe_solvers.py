"""The FE checks' solver runs: FEBio (a full solve, or its initialisation alone) and CalculiX, and
the coarse template they solve.

FEBio checks every element's Jacobian at its integration points when it initialises the model
("Negative jacobian detected during mesh initialization", exit 1). `initialises` reads and
initialises a copy of the file with <time_steps>0</time_steps>, which terminates normally without
assembling a stiffness matrix (seconds even for the 29.5k-node default solid, which the skyline
solver of the project's FEBio build does not solve in minutes): the FE checks' proof that FEBio
accepts a mesh. A deliberately inverted hex in such a copy is refused (tried on FEBio 4.11).

  executable(argv_index) -> path of febio4 (argument argv_index when given and executable, else PATH) or None
  solve(febio, feb_path) -> (ok, why, log): FEBio on the file in its folder (the .log beside it)
  initialises(febio, feb_path) -> (True, "") or (False, the log's error lines)
  ccx_solve(folder, stem) -> (ok, why, log): CalculiX on folder/stem.inp (the .dat beside it)
  ccx_displacements(dat) -> {node id: [ux, uy, uz]} of the ALL_NODES print block
  coarse_template(avm, path) -> the CompletedProcess of `avm template` writing the coarse template

The FE checks' start and finish (check_fe_*, check_feb_*):
  Failures()                       check_common's list of failed checks: .check(cond, what[, known])
                                   records and prints a failure (known=True only prints it), returns
                                   cond; .exit_code() prints the summary and returns 1 or 0
  febio_or_skip(argv_index)        febio4 (as executable()), or None after printing the SKIP line
  SKIP                             the exit code ctest reports as skipped (77)
  ccx_present(failures)            True when CalculiX's ccx is on PATH, else records that failure
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile

from check_common import Failures  # noqa: F401  (the FE checks use it as fe_solvers.Failures)


COARSE_TEMPLATE = ["--wall-columns", "48", "--wall-rows-below", "6", "--wall-rows-above", "6",
                   "--leaflet-u", "23", "--leaflet-v", "7"]
NORMAL_TERMINATION = "N O R M A L   T E R M I N A T I O N"
SKIP = 77


def febio_or_skip(argv_index):
    """febio4 as executable(argv_index) finds it, or None after printing the SKIP line (the caller
    then exits with SKIP)."""
    febio = executable(argv_index)
    if not febio:
        print(f"SKIP: FEBio not found (pass it as argument {argv_index} / AVM_FEBIO_EXECUTABLE, or put febio4 on PATH)")
    return febio


def ccx_present(failures):
    """True when CalculiX's ccx is on PATH; else records that as a failure (the checks need it)."""
    return failures.check(shutil.which("ccx") is not None, "ccx (Debian calculix-ccx) is not installed")


def executable(argv_index=None):
    """febio4: command-line argument argv_index when given and executable, else the one on PATH, else None."""
    if argv_index is not None and len(sys.argv) > argv_index and sys.argv[argv_index] and \
            os.access(sys.argv[argv_index], os.X_OK):
        return sys.argv[argv_index]
    return shutil.which("febio4")


def coarse_template(avm, path):
    """`avm template` of the coarse template (48 wall columns, 6 + 6 rows, 23 x 7 leaflets; 2214
    nodes as a one-layer solid, which FEBio's skyline solver solves in seconds) to path."""
    return subprocess.run([avm, "template", "--out", path, *COARSE_TEMPLATE], capture_output=True, text=True)


def _febio(febio, folder, name, timeout):
    """FEBio on folder/name: (exit code, None on a timeout; the .log's text or ""; stdout)."""
    try:
        p = subprocess.run([febio, "-i", name, "-silent"], cwd=folder, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, "", ""
    log_path = os.path.join(folder, name[:-4] + ".log")
    return p.returncode, open(log_path, errors="replace").read() if os.path.exists(log_path) else "", p.stdout


def solve(febio, feb_path, timeout=300):
    """FEBio on feb_path, run in its folder (it writes the .log and .xplt beside the file). ok: exit 0
    and NORMAL TERMINATION in the log; why: what failed with the log's (or stdout's) tail, else "";
    log: the log's text ("" when FEBio wrote none)."""
    folder, name = os.path.split(os.path.abspath(feb_path))
    code, log, out = _febio(febio, folder, name, timeout)
    if code is None:
        return False, f"FEBio did not finish {name} in {timeout} s", ""
    if code == 0 and NORMAL_TERMINATION in log:
        return True, "", log
    return False, f"FEBio exit {code} on {name}\n{log[-2000:] or out[-2000:]}", log


def ccx_solve(folder, stem, timeout=300):
    """CalculiX (one thread) on folder/stem.inp. ok: exit 0, 'Job finished' and no *ERROR in its
    output; why: what failed with the output's tail, else ""; log: its whole output."""
    try:
        p = subprocess.run(["ccx", "-i", stem], cwd=folder, capture_output=True, text=True, timeout=timeout,
                           env=dict(os.environ, OMP_NUM_THREADS="1"))
    except subprocess.TimeoutExpired:
        return False, f"ccx did not finish {stem} in {timeout} s", ""
    log = p.stdout + p.stderr
    if p.returncode == 0 and "Job finished" in log and "*ERROR" not in log:
        return True, "", log
    return False, f"ccx exit {p.returncode} on {stem}\n{log[-2000:]}", log


def ccx_displacements(dat):
    """Nodal U of the ALL_NODES print block of a CalculiX .dat (shells: the reference nodes)."""
    u, block = {}, None
    for line in open(dat):
        if "displacements" in line:
            block = line.split(" set ")[1].split()[0]
            continue
        f = line.split()
        if block == "ALL_NODES" and len(f) == 4:
            u[int(f[0])] = [float(v) for v in f[1:]]
    return u


def initialises(febio, feb_path, timeout=300):
    """FEBio reads and initialises a copy of feb_path with no time steps: (True, "") or (False, the
    log's error lines)."""
    with open(feb_path) as f:
        text = f.read()
    text, n = re.subn(r"<time_steps>\d+</time_steps>", "<time_steps>0</time_steps>", text, count=1)
    if n != 1:
        return False, f"{feb_path}: no <time_steps> in <Control>"
    with tempfile.TemporaryDirectory(prefix="avm-febio-init-") as tmp:
        copy = os.path.join(tmp, "init.feb")
        with open(copy, "w") as f:
            f.write(text)
        code, log, _ = _febio(febio, tmp, "init.feb", timeout)
    if code is None:
        return False, f"FEBio did not initialise {feb_path} in {timeout} s"
    if code == 0 and NORMAL_TERMINATION in log and "Negative jacobian" not in log:
        return True, ""
    errors = [line.strip(" *") for line in log.splitlines() if "ERROR" in line or "Negative jacobian" in line]
    return False, f"FEBio exit {code}: " + " | ".join(errors[:6] or [log[-400:]])
