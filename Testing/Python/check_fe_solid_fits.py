#!/usr/bin/python3
"""The solid export on FITTED valves of both families (avm synth --family 1 and 2, avm fit, avm export
--solid): the bars of avm_fe.h's "Contract", judged independently from the written .vtu with numpy.

For every fit: its shell export (which keeps the fitted nodes) is judged against the fit's guarantees
(fit_guarantees.py), and so is the fit by itself (`avm fit` warns "not a valid FE surface" when its
own check, avm_fit_quality with its fold definition, fails). A fit that meets them, or misses only the
median aspect bar (which the offset does not need), must export as a solid; a written solid must have every
surface node within 0.1 mm of the fit (SurfaceShift), no node below 20 % of nominal (OffsetThickness),
and every hex positive at the 2x2x2 Gauss points, the corners and the centre (recomputed here); on a
fit that meets the guarantees also at most 0.5 % of the nodes below 50 %. A fit that breaks them may
be refused instead: exit 1, the message naming the surface cell (or node), nothing written.
Every written solid's .feb must pass FEBio's initialisation (its Jacobian check at the integration
points; fe_solvers.py), and a copy of one with a hex turned inside out must not (so the check can fail).
Without FEBio (argument 3, else febio4 on PATH) or when no fit of the cohort meets the guarantees the
test exits 77 (ctest: skipped) after the other checks passed.
The cases run two at a time (the machine's two cores).

usage: check_fe_solid_fits.py AVM_BINARY [CASES_PER_FAMILY [FEBIO]]
"""
import concurrent.futures
import os
import re
import subprocess
import sys
import tempfile
import time

import meshio
import numpy as np

import fe_solvers
from fit_guarantees import broken_guarantees

FAILURES = fe_solvers.Failures()
check = FAILURES.check
GAUSS = 1 / np.sqrt(3)
REF = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1], [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], float)
POINTS = np.vstack([GAUSS * REF, REF, np.zeros((1, 3))])  # the solvers' points, as avm_fe_hex_jacobian


def solver_jacobian(x, h):
    """Smallest scaled Jacobian of each hex's trilinear map over Gauss points, corners and centre."""
    p = x[h]
    worst = np.full(len(h), np.inf)
    for a, b, c in POINTS:
        fa, fb, fc = 1 + REF[:, 0] * a, 1 + REF[:, 1] * b, 1 + REF[:, 2] * c
        g = np.stack([REF[:, 0] * fb * fc, REF[:, 1] * fa * fc, REF[:, 2] * fa * fb], 1) / 8
        J = np.einsum("kc,nkd->ncd", g, p)
        det = np.einsum("nd,nd->n", np.cross(J[:, 0], J[:, 1]), J[:, 2])
        worst = np.minimum(worst, det / np.prod(np.linalg.norm(J, axis=2), axis=1))
    return worst


def run(*args):
    return subprocess.run(list(args), capture_output=True, text=True)


def judge_solid(label, vtu, valid_fit):
    m = meshio.read(vtu)
    hexes = np.concatenate([b.data for b in m.cells])
    comp = np.concatenate(m.cell_data["ComponentId"])
    nv = len(m.points) // 3  # 2 layers: 3 copies of the surface
    node_comp = np.zeros(len(m.points), int)
    node_comp[hexes.ravel()] = np.repeat(comp, 8)
    nominal = np.where(node_comp[:nv] == 0, 1.8, 0.4)
    frac = m.point_data["OffsetThickness"][:nv] / nominal
    shift = m.point_data["SurfaceShift"][:nv]
    sj = solver_jacobian(m.points, hexes)
    below_half = np.count_nonzero(frac < 0.5)
    print(f"  {label}: solid {len(hexes)} hexes; surface moved max {shift.max():.4f} mm; thickness min "
          f"{100 * frac.min():.0f}% of nominal, {below_half} of {nv} nodes below 50%; solver-point Jacobian min {sj.min():.4f}")
    check(shift.max() <= 0.1 + 1e-9, f"{label}: a surface node moved {shift.max():.4f} mm")
    check(frac.min() >= 0.2 - 1e-9, f"{label}: a node thinned to {100 * frac.min():.1f}%")
    check(sj.min() > 0, f"{label}: a hex is <= 0 at a solver point ({sj.min()})")
    if valid_fit:
        check(below_half <= 0.005 * nv, f"{label}: {below_half} nodes below 50% (> 0.5% of {nv})")


def one_case(avm, febio, tmp, family, i):
    """Fit, shell, solid (.vtu and .feb) of one case; returns (valid, written, refused, febio_ok)."""
    label = f"family {family} case {i}"
    case = os.path.join(tmp, f"f{family}", f"case_{i:04d}")
    fitted = os.path.join(tmp, f"fit_{family}_{i}.vtp")
    p = run(avm, "fit", "--case", case, "--out", fitted, "--quiet")
    if p.returncode != 0:
        print(f"  {label}: the fit refused it ({p.stderr.strip()[:200]}); nothing to export")
        return 0, 0, 0, 0
    # The fit's own verdict (avm_fit_quality, its fold definition included) on stderr.
    fit_warning = p.stderr.strip() if "not a valid FE surface" in p.stderr else ""
    shell = os.path.join(tmp, f"shell_{family}_{i}.vtu")
    p = run(avm, "export", "--mesh", fitted, "--out", shell)
    check(p.returncode == 0, f"{label}: shell export exit {p.returncode}\n{p.stderr[-500:]}")
    if p.returncode != 0:
        return 0, 0, 0, 0
    sh = meshio.read(shell)
    broken = broken_guarantees(sh.points, np.concatenate([b.data for b in sh.cells]),
                               np.concatenate(sh.cell_data["ComponentId"]))
    if fit_warning:
        broken.append("the fit says: " + fit_warning.split("not a valid FE surface: ", 1)[-1][:160])
    solid = os.path.join(tmp, f"solid_{family}_{i}.vtu")
    t0 = time.monotonic()
    p = run(avm, "export", "--mesh", fitted, "--solid", "--layers", "2", "--out", solid)
    seconds = time.monotonic() - t0
    print(f"{label}: fit {'meets its guarantees' if not broken else 'breaks ' + '; '.join(broken)}; "
          f"solid export exit {p.returncode} in {seconds:.2f} s")
    # The offset needs no fold and sane corners; the aspect bar is the fit's business, so a fit that
    # misses only that is owed a solid too (a stricter test of the export than the bars alone).
    owed = all("median aspect ratio" in b and not any(w in b for w in ("folded", "inverted", "% of quads"))
               for b in broken)
    if p.returncode != 0:
        check(not owed, f"{label}: the solid export refused a fit without folds and with its corner angles in range:\n{p.stderr}")
        check(p.returncode == 1 and ("surface cell" in p.stderr or "surface node" in p.stderr) and fitted in p.stderr,
              f"{label}: the refusal names no file or surface cell (exit {p.returncode}):\n{p.stderr}")
        check(not os.path.exists(solid), f"{label}: a refused export left {solid}")
        print(f"  refused: {p.stderr.strip()[:240]}")
        return owed, 0, 1, 0
    judge_solid(label, solid, owed)
    febio_ok = 0
    if febio:
        feb = os.path.join(tmp, f"solid_{family}_{i}.feb")
        p = run(avm, "export", "--mesh", fitted, "--solid", "--layers", "2", "--out", feb)
        check(p.returncode == 0, f"{label}: the .feb export failed where the .vtu was written:\n{p.stderr}")
        if p.returncode == 0:
            ok, why = fe_solvers.initialises(febio, feb)
            check(ok, f"{label}: FEBio refuses the solid at initialisation: {why}")
            febio_ok = int(ok)
            print(f"  {label}: FEBio initialises the solid: {'yes' if ok else 'NO'}")
    return owed, 1, 0, febio_ok


def check_febio_refuses_inverted(avm, febio, tmp):
    """The FEBio check can fail: the coarse template's solid initialises, the same file with one hex
    turned inside out (its top and bottom faces swapped) is refused."""
    coarse = os.path.join(tmp, "coarse.vtp")
    run(avm, "template", "--wall-columns", "48", "--wall-rows-below", "6", "--wall-rows-above", "6",
        "--leaflet-u", "23", "--leaflet-v", "7", "--out", coarse)
    feb = os.path.join(tmp, "coarse_solid.feb")
    p = run(avm, "export", "--mesh", coarse, "--solid", "--layers", "1", "--out", feb)
    check(p.returncode == 0, f"coarse template solid export: {p.stderr}")
    ok, why = fe_solvers.initialises(febio, feb)
    check(ok, f"FEBio refuses the coarse template's solid: {why}")
    text = open(feb).read()
    m = re.search(r'<elem id="5">([^<]*)</elem>', text)
    ids = m.group(1).split(",")
    bad = os.path.join(tmp, "coarse_inverted.feb")
    with open(bad, "w") as f:
        f.write(text.replace(m.group(0), '<elem id="5">' + ",".join(ids[4:] + ids[:4]) + "</elem>"))
    ok, why = fe_solvers.initialises(febio, bad)
    check(not ok and "Negative jacobian" in why, f"FEBio initialised a solid with an inverted hex ({why})")
    print(f"FEBio check: the coarse template's solid initialises; with hex 5 inverted: refused ({why[:120]})")


def main():
    avm = sys.argv[1]
    per_family = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    febio = fe_solvers.executable(3)
    valid = refused = written = febio_ok = 0
    with tempfile.TemporaryDirectory(prefix="avm-fe-fits-") as tmp:
        if febio:
            check_febio_refuses_inverted(avm, febio, tmp)
        else:
            print("note: FEBio not found (argument 3 or febio4 on PATH): the solids' FEBio initialisation is not checked")
        for family in (1, 2):
            cohort = os.path.join(tmp, f"f{family}")
            p = run(avm, "synth", "--out", cohort, "--count", str(per_family), "--seed", "11", "--no-ct",
                    "--triangles", "20000", "--family", str(family))
            check(p.returncode == 0, f"synth family {family}: exit {p.returncode}\n{p.stderr[-500:]}")
        with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
            jobs = [pool.submit(one_case, avm, febio, tmp, family, i) for family in (1, 2) for i in range(per_family)]
            for job in jobs:
                v, w, r, f = job.result()
                valid, written, refused, febio_ok = valid + v, written + w, refused + r, febio_ok + f
    print(f"{2 * per_family} cases: {valid} fits owed a solid (no fold, corner angles in range); solids written {written}, refused {refused}; "
          f"FEBio initialised {febio_ok if febio else '-'} of {written}")
    if FAILURES:
        return FAILURES.exit_code()
    if valid == 0:
        print("SKIPPED: no fit of the cohort is free of folds with its corner angles in range, so the solid bars on valid fits were not judged")
        return fe_solvers.SKIP
    if not febio:
        print("SKIPPED: the bars passed, but without FEBio the solids' initialisation was not checked")
        return fe_solvers.SKIP
    return FAILURES.exit_code()


if __name__ == "__main__":
    sys.exit(main())
