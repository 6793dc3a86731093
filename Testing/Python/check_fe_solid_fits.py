#!/usr/bin/python3
"""The FE export on FITTED valves of both stress families (fit_stress_cases.h: family 1, the
parametric model pushed past `avm synth`'s ranges, and family 2, `avm synth --family 2`'s lofted
valves with Delaunay or segmentation-mesher surfaces), fitted by bench_fe_stress_fits with the fit
parameters given here (the defaults when none), at each surface noise asked for. The bars of
avm_fe.h's "Contract" are judged independently from the written files with numpy.

Per fit:
- Shells (.vtu, .inp, .feb) keep the fitted nodes: .vtu and .inp nodes equal the fit's (to the
  files' precision), .feb wall nodes too and its leaflet nodes are the fit's moved half the
  thickness along FEBio's director (FEBio's shells lie behind their nodes: the mid-surface is the
  fit's). Where the .inp gives normals (*NORMAL), every one is on the side its shell's corner faces
  (the corner's edge cross product along it positive: CalculiX's expansion there is not folded),
  and the nodal thickness is in (0, nominal].
- A fit is owed a solid when it is fold-free by the fit's own bars (no inverted and no folded quad,
  bench_fe_stress_fits's fsc_measure). Its solid must be written, with no surface node moved more
  than 0.1 mm (SurfaceShift; the largest move reported), no node below 20 % of nominal
  (OffsetThickness), at most 0.5 % of the nodes below 50 %, and every hex positive at the 2x2x2
  Gauss points, the corners and the centre (recomputed here; the minimum reported). A fold-free fit
  that the export reports as doubling back at the scale of the thickness (neighbouring quads that
  overlap at that scale although each corner passes the fit's fold test: a fold the fit's bars do
  not see) may be refused instead, naming the cell and saying so; written, it must meet the same
  bars except the 0.5 % one (printed).
- A fit that is not fold-free may be refused: exit 1, the message naming the file and the surface
  cell or node, nothing written, and the fit's broken guarantee named (avm export runs the fit's
  check on a refusal).
Every written solid's .feb must pass FEBio's initialisation (its Jacobian check at the integration
points; fe_solvers.py), and a copy of one with a hex turned inside out must not (so the check can fail).
Without FEBio, or when no fit is owed a solid, the test exits 77 (ctest: skipped) after the other
checks passed. The exports run two at a time (the machine's two cores).

usage: check_fe_solid_fits.py AVM STRESS_FITS [CASES_PER_FAMILY [FEBIO [NOISES [TRIANGLES [name=value ...]]]]]
  STRESS_FITS  the bench_fe_stress_fits binary, or @LINES=NOISE[,@LINES=NOISE...]: the JSON lines a
               bench_fe_stress_fits run printed (its fits already written; NOISES and the
               parameters are then ignored); NOISES a comma list of mm (default 0,0.1);
  name=value   fit parameters (fit_bench_common.h's names, e.g. place_template=1 corner_barrier=1)
"""
import concurrent.futures
import json
import os
import re
import subprocess
import sys
import tempfile
import time

import meshio
import numpy as np
import vtk
from vtk.util.numpy_support import vtk_to_numpy

import fe_solvers

FAILURES = fe_solvers.Failures()
check = FAILURES.check
GAUSS = 1 / np.sqrt(3)
REF = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1], [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], float)
POINTS = np.vstack([GAUSS * REF, REF, np.zeros((1, 3))])  # the solvers' points, as avm_fe_hex_jacobian
NOMINAL = {0: 1.8, 1: 0.4, 2: 0.4, 3: 0.4}  # avm export's default thickness per component (mm)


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


def read_fit(path):
    """Nodes, quads and component per quad of a fitted .vtp (VTK's reader)."""
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(path)
    r.Update()
    pd = r.GetOutput()
    x = vtk_to_numpy(pd.GetPoints().GetData()).astype(float)
    q = vtk_to_numpy(pd.GetPolys().GetData()).reshape(-1, 5)[:, 1:]
    return x, q, vtk_to_numpy(pd.GetCellData().GetArray("ComponentId")).astype(int)


def inp_nodes_normals(path):
    """*NODE coordinates (id order), {element: [(node, normal)]} of *NORMAL, {node: *NODAL THICKNESS}."""
    nodes, normals, thickness, block = [], {}, {}, None
    for line in open(path):
        if line.startswith("**"):
            continue
        if line.startswith("*"):
            block = line.strip().upper().split(",")[0]
            continue
        f = [v.strip() for v in line.split(",")]
        if block == "*NODE":
            nodes.append([float(v) for v in f[1:4]])
        elif block == "*NORMAL":
            normals.setdefault(int(f[0]) - 1, []).append((int(f[1]) - 1, np.array([float(v) for v in f[2:5]])))
        elif block == "*NODAL THICKNESS":
            thickness[int(f[0]) - 1] = float(f[1])
    return np.array(nodes), normals, thickness


def feb_nodes(path):
    text = open(path).read()
    return np.array([[float(v) for v in m.group(1).split(",")] for m in re.finditer(r"<node id=\"\d+\">([^<]*)</node>", text)])


def judge_shell(avm, tmp, label, fitted):
    """The shell export keeps the fitted nodes (.vtu, .inp, .feb) and its normals face its shells."""
    x, q, comp = read_fit(fitted)
    node_comp = np.zeros(len(x), int)
    node_comp[q.ravel()] = np.repeat(comp, 4)
    stem = os.path.join(tmp, f"{label.replace(' ', '_')}_shell")
    for ext in ("vtu", "inp", "feb"):
        p = run(avm, "export", "--mesh", fitted, "--out", f"{stem}.{ext}")
        if not check(p.returncode == 0, f"{label}: shell .{ext} export exit {p.returncode}\n{p.stderr[-400:]}"):
            return
    vtu = meshio.read(f"{stem}.vtu").points
    inp, normals, thickness = inp_nodes_normals(f"{stem}.inp")
    feb = feb_nodes(f"{stem}.feb")
    check(vtu.shape == x.shape and np.abs(vtu - x).max() == 0.0, f"{label}: the shell .vtu moved fitted nodes")
    check(inp.shape == x.shape and np.abs(inp - x).max() <= 1e-9 * max(1.0, np.abs(x).max()),
          f"{label}: the shell .inp moved fitted nodes (max {np.abs(inp - x).max() if inp.shape == x.shape else '-'} mm)")
    # FEBio's director: the unit sum of the unit facet normals (diagonal cross products) at a node.
    fn = np.cross(x[q[:, 2]] - x[q[:, 0]], x[q[:, 3]] - x[q[:, 1]])
    fn /= np.linalg.norm(fn, axis=1)[:, None]
    director = np.zeros_like(x)
    np.add.at(director, q.ravel(), np.repeat(fn, 4, axis=0))
    director /= np.maximum(np.linalg.norm(director, axis=1), 1e-300)[:, None]
    mid = feb - np.where(node_comp[:, None] > 0, 0.5 * np.vectorize(NOMINAL.get)(node_comp)[:, None] * director, 0.0) \
        if feb.shape == x.shape else None
    check(mid is not None and np.abs(mid - x).max() <= 1e-9 * max(1.0, np.abs(x).max()),
          f"{label}: the shell .feb's mid-surface is not the fit (max {np.abs(mid - x).max() if mid is not None else '-'} mm)")
    # Every *NORMAL on its shell's side at its corner: the corner's edge cross product along it is
    # positive (the thin limit of CalculiX's expansion there; on a warped quad the facet normal can
    # differ from the corner's, so the facet normal's cosine is only printed).
    worst_dot, worst_corner, thin = 1.0, 1.0, []
    for e, pairs in normals.items():
        for v, n in pairs:
            k = list(q[e]).index(v)
            a, b = x[q[e][(k + 1) % 4]] - x[v], x[q[e][(k + 3) % 4]] - x[v]
            worst_corner = min(worst_corner, float(np.cross(a, b) @ n / (np.linalg.norm(a) * np.linalg.norm(b))))
            worst_dot = min(worst_dot, float(n @ fn[e]))
    if thickness:
        t = np.array([thickness[i] / NOMINAL[node_comp[i]] for i in sorted(thickness)])
        check(t.min() > 0 and t.max() <= 1 + 1e-9, f"{label}: shell nodal thickness outside (0, nominal]: {t.min()}..{t.max()}")
        thin = t
    check(worst_corner > 0, f"{label}: a shell normal points away from its shell's corner (sine {worst_corner:.3f})")
    print(f"  {label}: shells keep the {len(x)} fitted nodes (.vtu, .inp; .feb mid-surface); "
          + (f"normals on their shells' side (smallest corner sine {worst_corner:.3f}; smallest cosine to the "
             f"facet normal {worst_dot:.3f}), nodal thickness "
             f"{100 * thin.min():.0f}-{100 * thin.max():.0f}% of nominal" if normals else "no normals (tangled surface)"))


def judge_solid(label, vtu, bar_half):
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
    print(f"  {label}: solid {len(hexes)} hexes; largest surface move {shift.max():.4f} mm; thickness min "
          f"{100 * frac.min():.0f}% of nominal, {below_half} of {nv} nodes below 50%; solver-point Jacobian min {sj.min():.4f}")
    check(shift.max() <= 0.1 + 1e-9, f"{label}: a surface node moved {shift.max():.4f} mm")
    check(frac.min() >= 0.2 - 1e-9, f"{label}: a node thinned to {100 * frac.min():.1f}%")
    check(sj.min() > 0, f"{label}: a hex is <= 0 at a solver point ({sj.min()})")
    if bar_half:
        check(below_half <= 0.005 * nv, f"{label}: {below_half} nodes below 50% (> 0.5% of {nv})")
    return below_half <= 0.005 * nv


def one_case(avm, febio, tmp, row):
    """Shell checks and the solid (.vtu, .feb) of one fit; returns the case's outcome as a dict."""
    label = f"family {row['family']} case {row['case']} noise {row['noise']} mm"
    fitted = row["mesh"]
    out = {"label": label, "owed": False, "written": False, "refused": False, "febio": False, "doubled_back": False}
    judge_shell(avm, tmp, label, fitted)
    fold_free = row["inverted"] == 0 and row["folded"] == 0
    stem = os.path.join(tmp, f"{label.replace(' ', '_')}_solid")
    t0 = time.monotonic()
    p = run(avm, "export", "--mesh", fitted, "--solid", "--layers", "2", "--out", stem + ".vtu")
    seconds = time.monotonic() - t0
    doubled = "doubles back at the scale of the thickness" in p.stdout + p.stderr
    out["doubled_back"] = fold_free and doubled
    out["owed"] = fold_free and not doubled
    print(f"{label}: fit {'fold-free' if fold_free else 'breaks the fold bars'} ({row['inverted']} inverted, "
          f"{row['folded']} folded, {100 * row['angle_share']:.2f}% in [30, 150] deg, worst median aspect "
          f"{row['aspect_worst']:.3f}){'; doubles back at the thickness scale' if doubled else ''}; "
          f"solid export exit {p.returncode} in {seconds:.2f} s")
    if p.returncode != 0:
        check(not out["owed"], f"{label}: the solid export refused a fold-free fit:\n{p.stderr}")
        check(p.returncode == 1 and ("surface cell" in p.stderr or "surface node" in p.stderr) and fitted in p.stderr,
              f"{label}: the refusal names no file or surface cell (exit {p.returncode}):\n{p.stderr}")
        check("FE-surface" in p.stderr or doubled,
              f"{label}: the refusal names neither the fit's broken guarantee nor the doubling back:\n{p.stderr}")
        check(not os.path.exists(stem + ".vtu"), f"{label}: a refused export left {stem}.vtu")
        print(f"  refused: {p.stderr.strip()[:300]}")
        out["refused"] = True
        return out
    out["written"] = True
    out["half_bar"] = judge_solid(label, stem + ".vtu", out["owed"])
    if febio:
        p = run(avm, "export", "--mesh", fitted, "--solid", "--layers", "2", "--out", stem + ".feb")
        check(p.returncode == 0, f"{label}: the .feb export failed where the .vtu was written:\n{p.stderr}")
        if p.returncode == 0:
            ok, why = fe_solvers.initialises(febio, stem + ".feb")
            check(ok, f"{label}: FEBio refuses the solid at initialisation: {why}")
            out["febio"] = ok
            print(f"  {label}: FEBio initialises the solid: {'yes' if ok else 'NO'}")
    return out


def check_febio_refuses_inverted(avm, febio, tmp):
    """The FEBio check can fail: the coarse template's solid initialises, the same file with one hex
    turned inside out (its top and bottom faces swapped) is refused."""
    coarse = os.path.join(tmp, "coarse.vtp")
    fe_solvers.coarse_template(avm, coarse)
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
    avm, stress_fits = sys.argv[1], sys.argv[2]
    per_family = int(sys.argv[3]) if len(sys.argv) > 3 else 2
    febio = fe_solvers.executable(4)
    noises = [float(v) for v in sys.argv[5].split(",")] if len(sys.argv) > 5 and sys.argv[5] else [0.0, 0.1]
    triangles = sys.argv[6] if len(sys.argv) > 6 and sys.argv[6] else "20000"
    params = sys.argv[7:]
    print(f"fit parameters: {' '.join(params) if params else 'the defaults'}; {per_family} cases per family, "
          f"noise {noises} mm, {triangles} triangles")
    outcomes = []
    with tempfile.TemporaryDirectory(prefix="avm-fe-fits-") as tmp:
        if febio:
            check_febio_refuses_inverted(avm, febio, tmp)
        else:
            print("note: FEBio not found (argument 4 or febio4 on PATH): the solids' FEBio initialisation is not checked")
        rows = []
        for item in stress_fits.split(",") if stress_fits.startswith("@") else []:
            lines, noise = item[1:].rsplit("=", 1)
            for line in open(lines):
                row = json.loads(line)
                row["noise"] = float(noise)
                if check(row.get("made") and row.get("mesh"), f"stress case {row} was not made or not fitted"):
                    rows.append(row)
        for noise in noises if not stress_fits.startswith("@") else []:
            folder = os.path.join(tmp, f"noise{noise:g}")
            os.makedirs(folder)
            p = run(stress_fits, folder, str(per_family), triangles, str(noise), "0", *params)
            check(p.returncode == 0, f"bench_fe_stress_fits (noise {noise}): exit {p.returncode}\n{p.stderr[-500:]}")
            for line in p.stdout.splitlines():
                row = json.loads(line)
                row["noise"] = noise
                if check(row.get("made") and row.get("mesh"), f"stress case {row} was not made or not fitted"):
                    rows.append(row)
        with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
            outcomes = list(pool.map(lambda r: one_case(avm, febio, tmp, r), rows))
    owed = [o for o in outcomes if o["owed"]]
    doubled = [o for o in outcomes if o["doubled_back"]]
    written = [o for o in outcomes if o["written"]]
    print(f"{len(outcomes)} fits: {len(owed) + len(doubled)} fold-free, of which {len(doubled)} double back at the "
          f"thickness scale; solids written {len(written)} (owed {sum(o['written'] for o in owed)} of {len(owed)}; "
          f"of the doubling-back ones {sum(o['written'] for o in doubled)}, {sum(o.get('half_bar', False) for o in doubled)} "
          f"within the 0.5 % bar), refused {sum(o['refused'] for o in outcomes)}; FEBio initialised "
          f"{sum(o['febio'] for o in written) if febio else '-'} of {len(written)}")
    if FAILURES:
        return FAILURES.exit_code()
    if not owed:
        print("SKIPPED: no fit is fold-free (without doubling back), so the solid bars on valid fits were not judged")
        return fe_solvers.SKIP
    if not febio:
        print("SKIPPED: the bars passed, but without FEBio the solids' initialisation was not checked")
        return fe_solvers.SKIP
    return FAILURES.exit_code()


if __name__ == "__main__":
    sys.exit(main())
