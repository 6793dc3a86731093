#!/usr/bin/python3
"""Independent read-back of `avm export` output with meshio (Debian python3-meshio) and
Python's XML parser: node and element counts, connectivity and node sets agree between the
Abaqus .inp, the .vtu and the FEBio .feb, and match the template's structure; bad command
lines fail with a message. meshio names quads CAX4P and hexes C3D8RH in Abaqus files (a known
quirk), so connectivity is compared, never type names.

usage: check_fe_export.py AVM_BINARY
"""
import os
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

import meshio
import numpy as np

FAILURES = []


def check(cond, what):
    if not cond:
        FAILURES.append(what)
        print("FAIL:", what)


def run(avm, *args, expect=0):
    p = subprocess.run([avm, *args], capture_output=True, text=True)
    check(p.returncode == expect, f"avm {' '.join(args)}: exit {p.returncode}, expected {expect}\n{p.stderr}")
    return p


def cells_of(mesh):
    blocks = [c.data for c in mesh.cells]
    return np.concatenate(blocks) if blocks else np.zeros((0, 0), int)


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
            fe_conn = {tuple(int(v) - 1 for v in e.text.split(",")) for e in elems}
            check(fe_conn == {tuple(r) for r in cv.tolist()}, f"{tag} feb: connectivity differs from the vtu")
            feb_sets = {s.get("name"): len(s.text.split(",")) for s in root.findall("./Mesh/NodeSet")}
            check(feb_sets.get("wall_outflow") == cols * copies, f"{tag} feb: wall_outflow {feb_sets.get('wall_outflow')}")
            domains = root.findall("./MeshDomains/*")
            check(len(domains) == 4 and all(d.tag == ("SolidDomain" if solid else "ShellDomain") for d in domains),
                  f"{tag} feb: domains {[d.tag for d in domains]}")
            if not solid:
                th = root.findall("./MeshData/ElementData[@type='shell thickness']")
                check(len(th) == 4, f"{tag} feb: {len(th)} shell thickness blocks")
            print(f"{tag}: {n_nodes} nodes, {n_elems} elements, {len(names)} node sets agree in inp/vtu/feb;"
                  f" scaled Jacobian min {sj.min():.3f}")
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
    if FAILURES:
        print(f"{len(FAILURES)} check(s) failed")
        return 1
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
