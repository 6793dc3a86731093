#!/usr/bin/python3
"""FEBio and CalculiX solve the same `avm export --demo-step` load case and agree.

For the coarse template (48 wall columns, 6 + 6 rows, 23 x 7 leaflets) and a coarse fit of it
(Testing/Data/fe/fitted_coarse_seed7_case0.vtp, an untangled fit: its one-layer solid and
the shells' expansion exist), each as shells and as a one-layer solid, the
demo step (rims fixed, a uniform pressure on the leaflets' aortic side) at 1/1000 of 80 mmHg,
so that both solvers are in the linear, small-strain range (peak displacement about a tenth of
the leaflet thickness; both solve it geometrically nonlinear, CalculiX with NLGEOM, one increment):
- both terminate normally (CalculiX: exit 0, 'Job finished', no *ERROR; FEBio: exit 0,
  NORMAL TERMINATION in its log);
- solids, same element on both sides (FEBio's hex8 and CalculiX's C3D8, `--full-integration`:
  trilinear, 2 x 2 x 2 Gauss points): every node's displacement agrees within 0.1 % of the peak
  displacement (0.01 % seen: the same element and the same nonlinear analysis; with CalculiX's
  linear step it was 0.31 %). The default C3D8R (one point, hourglass control) is solved too and its
  difference printed, not asserted: with one element through a 0.4 mm leaflet the fully
  integrated hex locks in bending and the reduced one does not, so they cannot agree;
- shells, FEBio's EAS quad4 shell (elastic-shell-eas) against CalculiX's S4 (expanded into a
  C3D8I): both bend as plate theory says (check_fe_shell_plate: within 3 % of beam theory,
  where FEBio's default quad4 shell is 4x too stiff and CalculiX's S4R 10x too soft), so the
  test asserts agreement: rms of the nodal differences < 5 % of the peak, largest < 22 %,
  peaks within 0.85-1.15 of each other, cosine > 0.975. FEBio's leaflet displacement is its
  shells' mid-surface ((front + back face) / 2), where the S4 reference nodes are. The
  template's leaflets are creased along their centre column (adjacent shells at 60-75
  degrees): CalculiX, left to compute its own normals, splits them there and joins the sides
  by a knot; one averaged normal across the crease (what the .inp wrote before) made its
  leaflets 25 % stiffer (rms 6.9 %, largest 41 %, FEBio's peak 1.33 x CalculiX's). The .inp
  now gives one normal per side where the shells meet at more than CalculiX's 20 degrees
  (avm_fe_expansion_directors): template rms 4.5 %, largest 14 %, peak ratio 1.03; fitted
  3.9 %, 17 %, 0.94 (results/fe.md). The largest differences sit at the free edge next to the
  commissures, where the leaflet cells are smallest.
Writes nothing outside a temporary folder. Without FEBio (argument 2, or febio4 on PATH) it
prints SKIP and exits 77, which ctest reports as skipped.

usage: check_fe_cross_solver.py AVM_BINARY [FEBIO_EXECUTABLE]
"""
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import fe_solvers

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURE = os.path.join(HERE, "..", "Data", "fe", "fitted_coarse_seed7_case0.vtp")
PRESSURE = 1.07e-5  # MPa: 80 mmHg / 1000
FAILURES = fe_solvers.Failures()
check = FAILURES.check
TIMEOUT = 300  # s per solver run (the test takes about 40 s of CPU; minutes of wall time under load)


def febio_displacements(log, mid_surface=()):
    """Nodal displacements of the last data record of an FEBio log: ux, uy, uz (the node; a
    shell's front face), or for the node ids in mid_surface the mean of front and back face
    ((u + s) / 2, s = sx, sy, sz, the shell's back-face displacement): the leaflet shells'
    mid-surface, which the .inp's S4 reference nodes are."""
    u = {}
    text = open(log, errors="replace").read()
    records = text.split("Data = ux;uy;uz")
    if len(records) < 2:
        return u
    for line in records[-1].splitlines()[1:]:
        f = line.split(",")
        if len(f) not in (4, 7):
            break
        v = [float(x) for x in f[1:]]
        n = int(f[0])
        u[n] = [(v[k] + v[k + 3]) / 2 for k in range(3)] if len(v) == 6 and n in mid_surface else v[:3]
    return u


def run_ccx(folder, stem, tag, known):
    t0 = time.time()
    ok, why, _ = fe_solvers.ccx_solve(folder, stem, TIMEOUT)
    check(ok, f"{tag}: {why}", known)
    return (fe_solvers.ccx_displacements(os.path.join(folder, stem + ".dat")) if ok else {}), time.time() - t0


def run_febio(febio, folder, stem, tag, known, mid_surface=()):
    t0 = time.time()
    ok, why, log = fe_solvers.solve(febio, os.path.join(folder, stem + ".feb"), TIMEOUT)
    check(ok, f"{tag}: {why}", known)
    iterations = "?" if not log else ""
    for line in log.splitlines():
        if "Total number of equilibrium iterations" in line:
            iterations = line.split(":")[-1].strip()
    return (febio_displacements(os.path.join(folder, stem + ".log"), mid_surface) if ok else {}), time.time() - t0, iterations


def compare(a, b):
    ids = sorted(set(a) & set(b))
    A = np.array([a[i] for i in ids])
    B = np.array([b[i] for i in ids])
    peak = float(np.linalg.norm(A, axis=1).max())
    diff = np.linalg.norm(A - B, axis=1)
    cosine = float((A * B).sum() / (np.linalg.norm(A) * np.linalg.norm(B)))
    return {"nodes": len(ids), "peak_ccx": peak, "peak_febio": float(np.linalg.norm(B, axis=1).max()),
            "max_diff": float(diff.max()) / peak, "rms_diff": float(np.sqrt((diff ** 2).mean())) / peak, "cosine": cosine}


def export(avm, mesh, out, *extra):
    p = subprocess.run([avm, "export", "--mesh", mesh, "--out", out, "--demo-step", "--pressure", str(PRESSURE), *extra],
                       capture_output=True, text=True)
    check(p.returncode == 0, f"avm export {out}: {p.stderr}")


def main():
    avm = sys.argv[1]
    febio = fe_solvers.febio_or_skip(2)
    if not febio:
        return fe_solvers.SKIP
    if not fe_solvers.ccx_present(FAILURES):
        return 1
    with tempfile.TemporaryDirectory() as tmp:
        tpl = os.path.join(tmp, "coarse.vtp")
        p = fe_solvers.coarse_template(avm, tpl)
        check(p.returncode == 0, f"avm template: {p.stderr}")
        for mesh_name, mesh in (("template", tpl), ("fitted", FIXTURE)):
            for solid in (False, True):
                tag = f"{mesh_name} {'solid' if solid else 'shell'}"
                known = False
                stem = f"{mesh_name}_{'solid' if solid else 'shell'}"
                extra = ["--solid", "--layers", "1"] if solid else []
                export(avm, mesh, os.path.join(tmp, stem + ".feb"), *extra)
                export(avm, mesh, os.path.join(tmp, stem + ".inp"), *extra, *(["--full-integration"] if solid else []))
                mid = () if solid else leaflet_nodes(os.path.join(tmp, stem + ".feb"))
                u_feb, t_feb, its = run_febio(febio, tmp, stem, tag, known, mid)
                u_ccx, t_ccx = run_ccx(tmp, stem, tag, known)
                if not u_feb or not u_ccx:
                    continue
                c = compare(u_ccx, u_feb)
                line = (f"{tag}: {c['nodes']} nodes; FEBio {t_feb:.1f} s ({its} iterations), CalculiX {t_ccx:.1f} s; "
                        f"peak |u| FEBio {c['peak_febio']:.4g} mm, CalculiX {c['peak_ccx']:.4g} mm; max difference "
                        f"{100 * c['max_diff']:.2f} % of the peak, rms {100 * c['rms_diff']:.2f} %, cosine {c['cosine']:.3f}")
                if solid:
                    print(line + " (hex8 vs C3D8)")
                    check(c["max_diff"] < 0.001, f"{tag}: FEBio and CalculiX C3D8 differ by {100 * c['max_diff']:.2f} % "
                          "of the peak (limit 0.1 %)", known)
                    # The default reduced-integration element, for the record.
                    export(avm, mesh, os.path.join(tmp, stem + "_r.inp"), *extra)
                    u_r, _ = run_ccx(tmp, stem + "_r", tag + " C3D8R", known)
                    if u_r:
                        r = compare(u_r, u_feb)
                        print(f"{tag}: FEBio hex8 vs CalculiX C3D8R: peak {r['peak_febio']:.4g} vs {r['peak_ccx']:.4g} mm, "
                              f"max difference {100 * r['max_diff']:.1f} % of the peak (formulations differ, not asserted)")
                else:
                    print(line + " (FEBio EAS quad4 shell mid-surface vs CalculiX S4)")
                    check(c["rms_diff"] < 0.05, f"{tag}: rms difference {100 * c['rms_diff']:.2f} % of the peak (limit 5 %)")
                    check(c["max_diff"] < 0.22, f"{tag}: largest difference {100 * c['max_diff']:.2f} % of the peak (limit 22 %)")
                    check(c["cosine"] > 0.975, f"{tag}: displacement fields point differently (cosine {c['cosine']:.3f})")
                    ratio = c["peak_febio"] / c["peak_ccx"]
                    check(0.85 < ratio < 1.15, f"{tag}: peak displacement ratio FEBio/CalculiX {ratio:.3g}")
                # Both push the leaflets towards the ventricle (aortic-side pressure): the mean
                # axial displacement of the leaflet free edges is negative along inflow->outflow.
                edge, axis = free_edges_and_axis(os.path.join(tmp, stem + ".feb"))
                for u, who in ((u_feb, "FEBio"), (u_ccx, "CalculiX")):
                    z = float(np.mean([np.dot(u[n], axis) for n in edge if n in u]))
                    check(z < 0, f"{tag}: {who} moves the free edges towards the outflow (mean {z:.3g} mm)")
    return FAILURES.exit_code()


def leaflet_nodes(feb):
    """Node ids of the .feb's Leaflet0..2 Elements blocks."""
    import xml.etree.ElementTree as ET
    root = ET.parse(feb).getroot()
    return {int(v) for block in root.findall("./Mesh/Elements") if block.get("name", "").startswith("Leaflet")
            for e in block.findall("elem") for v in e.text.split(",")}


def free_edges_and_axis(feb):
    """Node ids of the three leaflet free edges (every layer) and the unit axis from the inflow
    rim's centre to the outflow rim's, from the .feb's nodes and NodeSets."""
    import xml.etree.ElementTree as ET
    root = ET.parse(feb).getroot()
    xyz = {int(n.get("id")): [float(v) for v in n.text.split(",")] for n in root.findall("./Mesh/Nodes/node")}
    sets = {s.get("name"): [int(v) for v in s.text.split(",")] for s in root.findall("./Mesh/NodeSet")}
    edge = {n for name, ids in sets.items() if name.endswith("_free_edge") for n in ids}
    axis = np.mean([xyz[n] for n in sets["wall_outflow"]], axis=0) - np.mean([xyz[n] for n in sets["wall_inflow"]], axis=0)
    return edge, axis / np.linalg.norm(axis)


if __name__ == "__main__":
    sys.exit(main())
