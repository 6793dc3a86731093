#!/usr/bin/python3
"""Independent read-back of `avm export` output with meshio (Debian python3-meshio) and
Python's XML parser: node and element counts, connectivity and node sets agree between the
Abaqus .inp, the .vtu and the FEBio .feb, and match the template's structure; bad command
lines fail with a message. meshio names quads CAX4P and hexes C3D8RH in Abaqus files (a known
quirk), so connectivity is compared, never type names.

Also a solid's details (check_solid, on the coarse template): no inverted hex (Verdict's value in
the .vtu and an independent numpy recomputation of the corner and centre Jacobians, and of the
Jacobian at the 2x2x2 Gauss points the solvers use), the surface kept (SurfaceShift <= 0.1 mm),
every hex grows along its component's side of the surface, thinned nodes are reported and marked,
and CalculiX solves the static demo case on it. And a TANGLED fitted mesh
(Testing/Data/fe/fitted_coarse_seed3_case0.vtp, neighbouring quads overlapping near the leaflet
attachments) is refused: exit 1, the message names the file and the surface cell, nothing is
written (the export moves fitted nodes at most 0.1 mm, which cannot untangle it).

usage: check_fe_export.py AVM_BINARY
"""
import os
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

import meshio
import numpy as np

import fe_solvers

FAILURES = fe_solvers.Failures()
check = FAILURES.check
SMALL_PRESSURE = "1.07e-4"  # MPa, 80 mmHg / 100


def run(avm, *args, expect=0):
    p = subprocess.run([avm, *args], capture_output=True, text=True)
    check(p.returncode == expect, f"avm {' '.join(args)}: exit {p.returncode}, expected {expect}\n{p.stderr}")
    return p


def cells_of(mesh):
    blocks = [c.data for c in mesh.cells]
    return np.concatenate(blocks) if blocks else np.zeros((0, 0), int)


FIXTURE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "Data", "fe", "fitted_coarse_seed3_case0.vtp")
CORNERS = [(0, 1, 3, 4), (1, 2, 0, 5), (2, 3, 1, 6), (3, 0, 2, 7), (4, 7, 5, 0), (5, 4, 6, 1), (6, 5, 7, 2), (7, 6, 4, 3)]


def hex_scaled_jacobian(x, h):
    """Verdict's hex scaled Jacobian, recomputed: min over the 8 corners and the centre."""
    worst = np.full(len(h), np.inf)
    for c in CORNERS:
        o = x[h[:, c[0]]]
        e = [x[h[:, c[k]]] - o for k in (1, 2, 3)]
        det = np.einsum("ij,ij->i", np.cross(e[0], e[1]), e[2])
        worst = np.minimum(worst, det / np.prod([np.linalg.norm(v, axis=1) for v in e], axis=0))
    p = [x[h[:, k]] for k in range(8)]
    ax = [p[1] + p[2] + p[5] + p[6] - p[0] - p[3] - p[4] - p[7], p[2] + p[3] + p[6] + p[7] - p[0] - p[1] - p[4] - p[5],
          p[4] + p[5] + p[6] + p[7] - p[0] - p[1] - p[2] - p[3]]
    det = np.einsum("ij,ij->i", np.cross(ax[0], ax[1]), ax[2])
    return np.minimum(worst, det / np.prod([np.linalg.norm(v, axis=1) for v in ax], axis=0))


GAUSS = 1 / np.sqrt(3)
REF = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1], [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], float)


def gauss_jacobian(x, h):
    """Scaled Jacobian of the trilinear map at the 2x2x2 Gauss points (FEBio hex8, CalculiX C3D8), min per hex."""
    p = x[h]  # (n, 8, 3)
    worst = np.full(len(h), np.inf)
    for a, b, c in GAUSS * REF:
        fa, fb, fc = 1 + REF[:, 0] * a, 1 + REF[:, 1] * b, 1 + REF[:, 2] * c
        g = np.stack([REF[:, 0] * fb * fc, REF[:, 1] * fa * fc, REF[:, 2] * fa * fb], 1) / 8  # (8, 3)
        J = np.einsum("kc,nkd->ncd", g, p)  # columns dX/dxi, dX/deta, dX/dzeta
        det = np.einsum("nd,nd->n", np.cross(J[:, 0], J[:, 1]), J[:, 2])
        worst = np.minimum(worst, det / np.prod(np.linalg.norm(J, axis=2), axis=1))
    return worst


def check_tangled_refused(avm, tmp):
    """A tangled fitted mesh: refused with the file and the cell named, nothing written."""
    out = os.path.join(tmp, "tangled.inp")
    p = run(avm, "export", "--mesh", FIXTURE, "--solid", "--out", out, expect=1)
    print("tangled fixture:", p.stderr.strip()[:300])
    check("fitted_coarse_seed3_case0.vtp" in p.stderr and "surface cell" in p.stderr and "cell row" in p.stderr,
          f"tangled fixture: the refusal names no file or cell:\n{p.stderr}")
    check(not os.path.exists(out), "tangled fixture: a refused export left an output file")


def check_solid(avm, tmp, mesh):
    """Solid export of a valid surface: valid hexes at the solver points, the surface kept, consistent
    directions, reported thinning, CalculiX."""
    inp, vtu = os.path.join(tmp, "fitted.inp"), os.path.join(tmp, "fitted.vtu")
    # The demo step at 1/100 of 80 mmHg: CalculiX's geometrically nonlinear solve of it takes one
    # increment (at 80 mmHg its cut-backs took minutes); bench_fe_febio.py solves the full pressure.
    p = run(avm, "export", "--mesh", mesh, "--solid", "--layers", "2", "--demo-step", "--pressure", SMALL_PRESSURE,
            "--out", inp)
    run(avm, "export", "--mesh", mesh, "--solid", "--layers", "2", "--out", vtu)
    print(p.stdout.strip())
    check("scaled Jacobian (hex): min" in p.stdout, f"solid export printed no quality line:\n{p.stdout}")
    check("Jacobian at the solver points" in p.stdout, "solid export did not report the solver-point Jacobian")
    if not (os.path.exists(inp) and os.path.exists(vtu)):
        check(False, "solid export wrote nothing")
        return
    m_inp, m_vtu = meshio.read(inp, file_format="abaqus"), meshio.read(vtu)
    hexes = cells_of(m_vtu)
    surf_nodes = len(m_vtu.points) // 3
    check(len(m_inp.points) == len(m_vtu.points) == 3 * surf_nodes, f"solid: node counts inp {len(m_inp.points)} vtu {len(m_vtu.points)}")
    ci = cells_of(m_inp)
    check(ci.shape == hexes.shape and {tuple(r) for r in ci.tolist()} == {tuple(r) for r in hexes.tolist()},
          "solid: inp and vtu hexes differ")
    lower = {k.lower(): v for k, v in m_inp.point_sets.items()}
    for name in [k[4:] for k in m_vtu.point_data if k.startswith("set_")]:
        a = np.flatnonzero(m_vtu.point_data["set_" + name])
        b = np.sort(np.asarray(lower.get(name.lower(), []), dtype=int))
        check(np.array_equal(a, b), f"solid: node set {name} differs between inp ({len(b)}) and vtu ({len(a)})")
    sj_vtk = np.concatenate(m_vtu.cell_data["ScaledJacobian"])
    sj_np = hex_scaled_jacobian(m_vtu.points, hexes)
    check(sj_vtk.min() > 0 and sj_np.min() > 0, f"solid: inverted hex (Verdict min {sj_vtk.min()}, numpy {sj_np.min()})")
    check(np.allclose(sj_np, sj_vtk, atol=1e-6), f"solid: numpy and Verdict scaled Jacobians differ by {np.abs(sj_np - sj_vtk).max()}")
    gj = gauss_jacobian(m_vtu.points, hexes)
    check(gj.min() > 0, f"solid: a hex is negative at a Gauss point (min scaled {gj.min()})")
    shift = m_vtu.point_data["SurfaceShift"]
    check(shift.max() <= 0.1 + 1e-12, f"solid: a surface node moved {shift.max()} mm")
    print(f"solid: {len(hexes)} hexes, scaled Jacobian min {sj_np.min():.3f} p01 {np.percentile(sj_np, 1):.3f} "
          f"median {np.median(sj_np):.3f}; at the Gauss points min {gj.min():.3f}; surface moved max {shift.max():.4f} mm")
    # Directions consistent per component: every hex's through-thickness vector (top face centre
    # minus bottom face centre) points to the same side of its bottom face as the component's
    # quads face (wall: outward, away from the axis; leaflets: their own orientation), for all.
    comp = np.concatenate(m_vtu.cell_data["ComponentId"])
    x = m_vtu.points
    up = x[hexes[:, 4:]].mean(1) - x[hexes[:, :4]].mean(1)
    area = np.cross(x[hexes[:, 2]] - x[hexes[:, 0]], x[hexes[:, 3]] - x[hexes[:, 1]])
    side = np.einsum("ij,ij->i", up, area)
    for c in range(4):
        check(np.all(side[comp == c] > 0), f"solid: component {c} has {np.count_nonzero(side[comp == c] <= 0)} hexes "
              "growing against their face")
    wall = comp == 0
    inflow = x[:surf_nodes][m_vtu.point_data["set_wall_inflow"][:surf_nodes] == 1].mean(0)
    outflow = x[:surf_nodes][m_vtu.point_data["set_wall_outflow"][:surf_nodes] == 1].mean(0)
    axis = (outflow - inflow) / np.linalg.norm(outflow - inflow)
    radial = x[hexes[wall, :4]].mean(1) - inflow
    radial -= np.outer(radial @ axis, axis)
    outward = np.einsum("ij,ij->i", up[wall], radial) > 0
    check(outward.mean() > 0.99, f"solid: only {100 * outward.mean():.1f}% of wall hexes grow away from the axis")
    # Thinning is reported, never silent: OffsetThickness below nominal exactly where THINNED says.
    th = m_vtu.point_data["OffsetThickness"]
    node_comp = np.zeros(len(x), int)
    node_comp[hexes.ravel()] = np.repeat(comp, 8)
    nominal = np.where(node_comp == 0, 1.8, 0.4)
    thin_nodes = th < nominal * (1 - 1e-9)
    thin_elems = np.flatnonzero(thin_nodes[hexes[:, :4]].any(1))
    elset = {k.lower(): v for k, v in m_inp.cell_sets.items()}.get("thinned")
    if thin_elems.size:
        check("thickness reduced below nominal" in p.stdout, "solid: thinning not reported on stdout")
        check(elset is not None, "solid: THINNED element set missing although nodes were thinned")
    check((elset is None) == (thin_elems.size == 0), "solid: THINNED set present without thinned nodes")
    if elset is not None:
        ids = np.sort(np.concatenate([np.asarray(v).ravel() for v in elset]))
        check(len(ids) == len(thin_elems), f"solid: THINNED has {len(ids)} elements, thinned nodes touch {len(thin_elems)}")
    # CalculiX solves the static demo case (rims clamped, leaflet pressure) on the solid.
    if not fe_solvers.ccx_present(FAILURES):
        return
    ok, why, log = fe_solvers.ccx_solve(tmp, "fitted", timeout=900)
    check(ok, f"ccx on the solid: {why}")
    check("no tied MPC" not in log, "ccx: some leaflet attachment nodes found no wall face to tie to")
    u = {}
    block = None
    dat = os.path.join(tmp, "fitted.dat")
    for line in open(dat) if os.path.exists(dat) else []:
        if "displacements" in line:
            block = line.split(" set ")[1].split()[0]
            u[block] = []
            continue
        f = line.split()
        if block and len(f) == 4:
            u[block].append([float(v) for v in f[1:]])
    free = np.linalg.norm(np.array(u.get("LEAFLET0_FREE_EDGE", [[np.nan] * 3])), axis=1).max()
    hinge = np.linalg.norm(np.array(u.get("H0", [[np.nan] * 3])), axis=1).max()
    print(f"ccx solid: max |U| leaflet 0 free edge {free:.4g} mm, hinge H0 {hinge:.4g} mm")
    check(np.isfinite(free) and free > 1e-4, f"ccx solid: free edge displacement {free}")
    check(hinge < 0.5 * free, f"ccx solid: hinge {hinge} vs free edge {free}: leaflet not tied?")
    # The SHELL: CalculiX expands each S4 into a C3D8I along the node normals, which folds where
    # the surface curves tightly unless the .inp gives normals that keep it valid and *NODAL THICKNESS.
    shell_inp = os.path.join(tmp, "fitted_shell.inp")
    p = run(avm, "export", "--mesh", mesh, "--demo-step", "--pressure", SMALL_PRESSURE, "--out", shell_inp)
    text = open(shell_inp).read() if os.path.exists(shell_inp) else ""
    check("*NORMAL" in text and "*NODAL THICKNESS" in text and ", NODAL THICKNESS" in text,
          "shell .inp has no offset normals / nodal thickness")
    m_sh = meshio.read(shell_inp, file_format="abaqus") if text else None
    if m_sh is not None:
        check(len(m_sh.points) == surf_nodes, f"shell: {len(m_sh.points)} nodes, expected {surf_nodes}")
    ok, why, log = fe_solvers.ccx_solve(tmp, "fitted_shell", timeout=900)
    check(ok, f"ccx on the shell: {why}")
    check("no tied MPC" not in log, "ccx shell: some leaflet attachment nodes found no wall face to tie to")
    print(f"ccx shell: ok {ok}, finished {'Job finished' in log}, *ERROR lines {log.count('*ERROR')}")


def main():
    avm = sys.argv[1]
    cols, below, above, lu, lv = 48, 4, 6, 15, 7
    n_surf = cols * (below + above + 1) + 3 * lu * lv
    q_surf = cols * (below + above) + 3 * (lu - 1) * (lv - 1)
    with tempfile.TemporaryDirectory() as tmp:
        tpl = os.path.join(tmp, "coarse.vtp")
        run(avm, "template", "--out", tpl, "--wall-columns", str(cols), "--wall-rows-below", str(below),
            "--wall-rows-above", str(above), "--leaflet-u", str(lu), "--leaflet-v", str(lv))
        for solid, layers in ((False, 1), (True, 2), (True, 3)):
            tag = f"solid{layers}" if solid else "shell"
            extra = ["--solid", "--layers", str(layers)] if solid else []
            files = {}
            for fmt in ("inp", "vtu", "feb"):
                files[fmt] = os.path.join(tmp, f"{tag}.{fmt}")
                run(avm, "export", "--mesh", tpl, "--format", fmt, "--out", files[fmt], "--thickness",
                    "leaflet=0.4,wall=1.8", *extra)
            n_nodes = n_surf * (layers + 1 if solid else 1)
            n_elems = q_surf * layers
            npe = 8 if solid else 4
            inp = meshio.read(files["inp"], file_format="abaqus")
            vtu = meshio.read(files["vtu"])
            ci, cv = cells_of(inp), cells_of(vtu)
            check(len(inp.points) == n_nodes, f"{tag} inp: {len(inp.points)} nodes, expected {n_nodes}")
            check(len(vtu.points) == n_nodes, f"{tag} vtu: {len(vtu.points)} nodes, expected {n_nodes}")
            check(ci.shape == (n_elems, npe), f"{tag} inp cells {ci.shape}, expected {(n_elems, npe)}")
            check(cv.shape == (n_elems, npe), f"{tag} vtu cells {cv.shape}, expected {(n_elems, npe)}")
            check(np.allclose(inp.points, vtu.points, atol=1e-9), f"{tag}: inp and vtu node coordinates differ")
            # The .inp lists elements per component (ELSET blocks); compare as sets of rows.
            if ci.shape == cv.shape:
                si = {tuple(r) for r in ci.tolist()}
                sv = {tuple(r) for r in cv.tolist()}
                check(si == sv, f"{tag}: inp and vtu connectivity differ")
            types = {c.type for c in vtu.cells}
            check(types == {"hexahedron" if solid else "quad"}, f"{tag} vtu cell types {types}")
            # Node sets: the .inp's *NSET (meshio point_sets, 0-based) against the .vtu's set_ arrays.
            names = [k[4:] for k in vtu.point_data if k.startswith("set_")]
            check(len(names) >= 20, f"{tag}: only {len(names)} node set arrays in the vtu")
            lower = {k.lower(): v for k, v in inp.point_sets.items()}
            for name in names:
                a = np.flatnonzero(vtu.point_data["set_" + name])
                b = np.sort(np.asarray(lower.get(name.lower(), []), dtype=int))
                check(np.array_equal(a, b), f"{tag}: node set {name} differs between inp ({len(b)}) and vtu ({len(a)})")
            copies = layers + 1 if solid else 1
            for name, size in (("wall_inflow", cols), ("leaflet0_attachment", lu), ("leaflet2_free_edge", lu), ("H0", 1),
                               ("C20", 1)):
                got = len(lower.get(name.lower(), []))
                check(got == size * copies, f"{tag}: node set {name} has {got} nodes, expected {size * copies}")
            for es in ("wall", "leaflet0", "leaflet1", "leaflet2"):
                check(es in {k.lower() for k in inp.cell_sets}, f"{tag}: element set {es} missing from the inp")
            comp = np.concatenate(vtu.cell_data["ComponentId"])
            check(np.count_nonzero(comp == 0) == cols * (below + above) * layers, f"{tag}: wall element count")
            sj = np.concatenate(vtu.cell_data["ScaledJacobian"])
            check(sj.min() > 0, f"{tag}: scaled Jacobian min {sj.min()}")
            # FEBio: a well-formed febio_spec 4.0 with the same nodes, elements and node sets.
            root = ET.parse(files["feb"]).getroot()
            check(root.tag == "febio_spec" and root.get("version") == "4.0", f"{tag} feb root {root.tag} {root.attrib}")
            nodes = root.findall("./Mesh/Nodes/node")
            elems = root.findall("./Mesh/Elements/elem")
            check(len(nodes) == n_nodes, f"{tag} feb: {len(nodes)} nodes")
            check(len(elems) == n_elems, f"{tag} feb: {len(elems)} elements")
            # Same elements; the wall's shells are written reversed in the .feb (FEBio's shells
            # lie behind their nodes, so the reversal makes the wall grow outward; avm_fe.h).
            wall_block = root.find("./Mesh/Elements[@name='Wall']")
            fe_rows = [tuple(int(v) - 1 for v in e.text.split(",")) for e in elems]
            wall_ids = {int(e.get("id")) for e in wall_block} if wall_block is not None else set()
            fe_conn = set()
            for e, r in zip(elems, fe_rows):
                if not solid and int(e.get("id")) in wall_ids:
                    r = (r[0], r[3], r[2], r[1])
                fe_conn.add(r)
            check(fe_conn == {tuple(r) for r in cv.tolist()}, f"{tag} feb: connectivity differs from the vtu")
            feb_sets = {s.get("name"): len(s.text.split(",")) for s in root.findall("./Mesh/NodeSet")}
            check(feb_sets.get("wall_outflow") == cols * copies, f"{tag} feb: wall_outflow {feb_sets.get('wall_outflow')}")
            domains = root.findall("./MeshDomains/*")
            check(len(domains) == 4 and all(d.tag == ("SolidDomain" if solid else "ShellDomain") for d in domains),
                  f"{tag} feb: domains {[d.tag for d in domains]}")
            if not solid:
                th = {d.get("name"): float(d.findtext("shell_thickness", "nan")) for d in domains}
                check(th == {"Wall": 1.8, "Leaflet0": 0.4, "Leaflet1": 0.4, "Leaflet2": 0.4},
                      f"{tag} feb: shell_thickness per ShellDomain {th}")
            print(f"{tag}: {n_nodes} nodes, {n_elems} elements, {len(names)} node sets agree in inp/vtu/feb;"
                  f" scaled Jacobian min {sj.min():.3f}")
        check_tangled_refused(avm, tmp)
        check_solid(avm, tmp, tpl)
        # Bad command lines fail with a message and write nothing.
        bad = os.path.join(tmp, "bad.inp")
        p = run(avm, "export", "--mesh", tpl, "--format", "stl", "--out", bad, expect=2)
        check("unknown format 'stl'" in p.stderr, f"bad format message: {p.stderr}")
        p = run(avm, "export", "--mesh", tpl, "--format", "inp", "--thickness", "leaflet=thin", "--out", bad, expect=2)
        check("leaflet" in p.stderr and "thickness" in p.stderr, f"bad thickness message: {p.stderr}")
        p = run(avm, "export", "--mesh", tpl, "--format", "inp", "--thickness", "valve=1", "--out", bad, expect=2)
        check("unknown key 'valve'" in p.stderr, f"unknown thickness key message: {p.stderr}")
        p = run(avm, "export", "--mesh", os.path.join(tmp, "missing.vtp"), "--out", bad, expect=1)
        check("missing.vtp" in p.stderr, f"missing mesh message: {p.stderr}")
        check(not os.path.exists(bad), "a failed export left an output file")
    return FAILURES.exit_code()


if __name__ == "__main__":
    sys.exit(main())
