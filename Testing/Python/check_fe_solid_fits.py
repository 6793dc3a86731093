#!/usr/bin/python3
"""The solid export on FITTED valves of both families (avm synth --family 1 and 2, avm fit, avm export
--solid): the bars of avm_fe.h's "Contract", judged independently from the written .vtu with numpy.

For every fit: its shell export (which keeps the fitted nodes) is judged against the fit's guarantees
(fit_guarantees.py). A fit that meets them must export as a solid; a written solid must have every
surface node within 0.1 mm of the fit (SurfaceShift), no node below 20 % of nominal (OffsetThickness),
and every hex positive at the 2x2x2 Gauss points, the corners and the centre (recomputed here); on a
fit that meets the guarantees also at most 0.5 % of the nodes below 50 %. A fit that breaks them may
be refused instead: exit 1, the message naming the surface cell (or node), nothing written.
When no fit of the cohort meets the guarantees the bars on valid fits cannot be judged: the test
then exits 77 (ctest: skipped), after the other checks passed.

usage: check_fe_solid_fits.py AVM_BINARY [CASES_PER_FAMILY]
"""
import os
import subprocess
import sys
import tempfile
import time

import meshio
import numpy as np

from fit_guarantees import broken_guarantees

FAILURES = []
GAUSS = 1 / np.sqrt(3)
REF = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1], [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], float)
POINTS = np.vstack([GAUSS * REF, REF, np.zeros((1, 3))])  # the solvers' points, as avm_fe_hex_jacobian


def check(cond, what):
    if not cond:
        FAILURES.append(what)
        print("FAIL:", what)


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


def main():
    avm = sys.argv[1]
    per_family = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    valid, refused, written = 0, 0, 0
    with tempfile.TemporaryDirectory(prefix="avm-fe-fits-") as tmp:
        for family in (1, 2):
            cohort = os.path.join(tmp, f"f{family}")
            p = run(avm, "synth", "--out", cohort, "--count", str(per_family), "--seed", "11", "--no-ct",
                    "--triangles", "20000", "--family", str(family))
            check(p.returncode == 0, f"synth family {family}: exit {p.returncode}\n{p.stderr[-500:]}")
            for i in range(per_family):
                label = f"family {family} case {i}"
                case = os.path.join(cohort, f"case_{i:04d}")
                fitted = os.path.join(tmp, f"fit_{family}_{i}.vtp")
                p = run(avm, "fit", "--case", case, "--out", fitted, "--quiet")
                if p.returncode != 0:
                    print(f"  {label}: the fit refused it ({p.stderr.strip()[:200]}); nothing to export")
                    continue
                shell = os.path.join(tmp, f"shell_{family}_{i}.vtu")
                p = run(avm, "export", "--mesh", fitted, "--out", shell)
                check(p.returncode == 0, f"{label}: shell export exit {p.returncode}\n{p.stderr[-500:]}")
                if p.returncode != 0:
                    continue
                sh = meshio.read(shell)
                broken = broken_guarantees(sh.points, np.concatenate([b.data for b in sh.cells]),
                                           np.concatenate(sh.cell_data["ComponentId"]))
                valid += not broken
                solid = os.path.join(tmp, f"solid_{family}_{i}.vtu")
                t0 = time.monotonic()
                p = run(avm, "export", "--mesh", fitted, "--solid", "--layers", "2", "--out", solid)
                seconds = time.monotonic() - t0
                print(f"{label}: fit {'meets its guarantees' if not broken else 'breaks ' + '; '.join(broken)}; "
                      f"solid export exit {p.returncode} in {seconds:.2f} s")
                if p.returncode == 0:
                    written += 1
                    judge_solid(label, solid, not broken)
                else:
                    refused += 1
                    check(bool(broken), f"{label}: the solid export refused a fit that meets its guarantees:\n{p.stderr}")
                    check(p.returncode == 1 and ("surface cell" in p.stderr or "surface node" in p.stderr) and fitted in p.stderr,
                          f"{label}: the refusal names no file or surface cell (exit {p.returncode}):\n{p.stderr}")
                    check(not os.path.exists(solid), f"{label}: a refused export left {solid}")
                    print(f"  refused: {p.stderr.strip()[:240]}")
    print(f"{2 * per_family} cases: {valid} fits meet the fit's guarantees; solids written {written}, refused {refused}")
    if FAILURES:
        print(f"{len(FAILURES)} check(s) failed")
        return 1
    if valid == 0:
        print("SKIPPED: no fit of the cohort meets the fit's guarantees, so the solid bars on valid fits were not judged")
        return 77
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
