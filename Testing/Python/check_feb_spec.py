#!/usr/bin/python3
"""The FEBio .feb export checked against the rules of FEBio 4's reader, against the .inp of
the same mesh, and (when FEBio is found) by FEBio itself.

What it checks, with Python's own XML parser (xml.etree) and meshio for the Abaqus file, on
shell and solid exports (with and without --demo-step) of the tests' coarse template and of a
fitted mesh (Testing/Data/fe/fitted_coarse_seed7_case0.vtp, an untangled coarse fit):

1. The rules of FEBio 4's reader for febio_spec 4.0 (FEBio's public sources, FEBioXML/*4.cpp,
   and what FEBio 4.11 refused or ignored when it ran the files):
   - root febio_spec, version "4.0"; the first section is Module; every top-level section is
     one the 4.0 map knows; Material and Mesh come before MeshDomains, MeshData after it;
   - Control has a <solver type="solid"> (FEBio 4.11 refuses a Control without one:
     'Component "" needs to have property "solver" defined'), time_steps >= 1, step_size > 0;
   - Mesh holds only Nodes, Elements, NodeSet, Surface, Edge, ElementSet, SurfacePair,
     DiscreteSet; Elements have a unique name and type hex8 or quad4 with 8 or 4 node ids;
     node and element ids are unique; every id used is a defined node; NodeSets and Surfaces
     are named, non-empty, on defined nodes;
   - MeshDomains: one SolidDomain / ShellDomain per Elements block naming a Material; shells
     have shell_thickness > 0;
   - MeshData: ElementData with a name; type mat_axis gives every element of its block (lid
     1..n) a unit first axis a and a unit second axis d orthogonal to it;
   - Material: ids 1..n, unique names; "isotropic elastic" with E > 0, 0 <= v < 0.5, or
     "Holzapfel-Gasser-Ogden" with c, k1, k2 >= 0, 0 <= kappa <= 1/3, k > 0;
   - Boundary: "zero displacement" on a defined node_set with x/y/z_dof 0 or 1, and "linear
     constraint"s (node, dof x/y/z, child_dofs on defined nodes with weights summing to 1; no
     parent node is a child, and no parent node is fixed), the leaflet-wall coupling; there is
     no tied-elastic Contact (FEBio 4.11 found no contact pairs for it on the leaflets'
     attachment faces, so the leaflets were free);
   - Loads: a pressure surface_load on a defined Surface with a defined load controller.
2. Against the Abaqus .inp export of the same mesh (read with meshio): the same node
   coordinates; each Elements block has the connectivity of the .inp element set of that
   component (the wall's shells reversed: FEBio's shells lie behind their nodes); every NodeSet
   equals the .inp NSET of that name; the wall tie Surface is the lumen face of the .inp's
   WALL_TIE elements; every leaflet attachment node (every layer) is constrained in x, y and
   z to nodes of those faces, at a point within the tie tolerance of the node.
3. Geometry FEBio needs: every hex8 has a positive Jacobian at its corners and at its
   2 x 2 x 2 Gauss points (FEBio stops on a negative Jacobian at an integration point); every
   quad4 is non-degenerate; the pressure surface faces the leaflets' aortic side.
4. The checker can fail: broken copies of a valid file (a node id that does not exist, a domain
   naming no material, a shell domain without thickness, a NodeSet on an undefined node, an
   ElementData without name, a section before Module, a Control without solver, a linear
   constraint on an undefined node) must each be refused.
5. FEBio (argument 2, or febio4 on PATH), when found, reads and solves every file without load
   (exit 0, NORMAL TERMINATION); the demo step is solved by check_fe_cross_solver.

usage: check_feb_spec.py AVM_BINARY [FEBIO_EXECUTABLE]
"""
import copy
import shutil
import os
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

import meshio
import numpy as np

import fe_solvers

FAILURES = fe_solvers.Failures()


# FEBio 4's section map for febio_spec 4.0 (FEBioImport::BuildFileSectionMap).
TOP_SECTIONS = {"Module", "Globals", "Output", "Control", "Material", "Mesh", "MeshDomains", "Include", "Initial",
                "Boundary", "Loads", "Contact", "Discrete", "Constraints", "Code", "MeshData", "LoadData", "Rigid",
                "Step", "MeshAdaptor"}
MESH_CHILDREN = {"Nodes", "Elements", "NodeSet", "Surface", "Edge", "ElementSet", "SurfacePair", "DiscreteSet"}
NODES_PER = {"hex8": 8, "quad4": 4}
DOMAIN_OF = {"hex8": "SolidDomain", "quad4": "ShellDomain"}
COMPONENT_ELSET = {"Wall": "WALL", "Leaflet0": "LEAFLET0", "Leaflet1": "LEAFLET1", "Leaflet2": "LEAFLET2"}


def check(cond, what, sink=None, known=False):
    """Records a failure unless cond; known=True only prints it (no caller passes it now)."""
    if not cond and known:
        print("KNOWN FAILURE:", what.splitlines()[0])
        return cond
    if not cond:
        (FAILURES if sink is None else sink).append(what)
        if sink is None:
            print("FAIL:", what)
    return cond


def ints(text):
    return [int(v) for v in text.replace("\n", ",").split(",") if v.strip()]


def spec_errors(root):
    """FEBio 4 reader rules (see the module docstring); returns a list of what breaks them."""
    err = []
    ok = lambda cond, what: check(cond, what, err)  # noqa: E731
    ok(root.tag == "febio_spec" and root.get("version") == "4.0", f"root {root.tag} version {root.get('version')}")
    sections = [c.tag for c in root]
    ok(sections and sections[0] == "Module", f"first section {sections[:1]}, FEBio 4 requires Module first")
    for s in sections:
        ok(s in TOP_SECTIONS, f"unknown top-level section {s}")
    pos = {s: i for i, s in reversed(list(enumerate(sections)))}
    for before, after in (("Material", "MeshDomains"), ("Mesh", "MeshDomains"), ("MeshDomains", "MeshData")):
        if before in pos and after in pos:
            ok(pos[before] < pos[after], f"{before} must come before {after}")
    ok("Mesh" in pos and "MeshDomains" in pos and "Material" in pos, "Material, Mesh and MeshDomains are required")
    # Materials
    mats = root.findall("./Material/material")
    ok(sorted(int(m.get("id", "0")) for m in mats) == list(range(1, len(mats) + 1)), "material ids are not 1..n")
    mat_names = [m.get("name") for m in mats]
    ok(len(set(mat_names)) == len(mat_names) and None not in mat_names, f"material names {mat_names}")
    for m in mats:
        if m.get("type") == "Holzapfel-Gasser-Ogden":
            c, k1, k2, kappa, k = (float(m.findtext(n, "nan")) for n in ("c", "k1", "k2", "kappa", "k"))
            ok(c >= 0 and k1 >= 0 and k2 >= 0 and 0 <= kappa <= 1 / 3 and k > 0,
               f"material {m.get('name')}: c {c} k1 {k1} k2 {k2} kappa {kappa} k {k}")
            continue
        ok(m.get("type") == "isotropic elastic", f"material {m.get('name')} type {m.get('type')}")
        E, v = float(m.findtext("E", "nan")), float(m.findtext("v", "nan"))
        ok(E > 0 and 0 <= v < 0.5, f"material {m.get('name')}: E {E}, v {v}")
    # Control: FEBio 4.11 refuses a Control without a solver.
    solver = root.find("./Control/solver")
    ok(solver is not None and solver.get("type") == "solid", "Control has no <solver type=\"solid\">")
    ok(int(root.findtext("./Control/time_steps", "0")) >= 1 and float(root.findtext("./Control/step_size", "0")) > 0,
       "Control: time_steps / step_size")
    # Mesh
    mesh = root.find("Mesh")
    if mesh is None:
        return err
    for c in mesh:
        ok(c.tag in MESH_CHILDREN, f"Mesh child {c.tag} is not read by FEBio 4")
    node_ids = []
    for block in mesh.findall("Nodes"):
        for n in block:
            ok(n.tag == "node", f"Nodes child {n.tag}")
            node_ids.append(int(n.get("id")))
            ok(len([float(v) for v in n.text.split(",")]) == 3, f"node {n.get('id')} has not 3 coordinates")
    nodes = set(node_ids)
    ok(len(nodes) == len(node_ids), "duplicate node ids")
    blocks, elem_ids = {}, []
    for block in mesh.findall("Elements"):
        name, etype = block.get("name"), block.get("type")
        ok(name is not None and etype is not None, "Elements without name or type")
        ok(name not in blocks, f"duplicate Elements name {name}")
        ok(etype in NODES_PER, f"Elements {name}: type {etype}")
        blocks[name] = etype
        for e in block:
            elem_ids.append(int(e.get("id")))
            conn = ints(e.text)
            ok(len(conn) == NODES_PER.get(etype, -1), f"element {e.get('id')} of {name}: {len(conn)} nodes")
            ok(set(conn) <= nodes, f"element {e.get('id')} of {name} uses undefined nodes")
    ok(len(set(elem_ids)) == len(elem_ids), "duplicate element ids")
    set_names = []
    for s in mesh.findall("NodeSet"):
        ok(s.get("name") is not None and len(s) == 0, f"NodeSet {s.get('name')} must be a named leaf")
        set_names.append(s.get("name"))
        ok(set(ints(s.text or "")) <= nodes and ints(s.text or ""), f"NodeSet {s.get('name')} empty or on undefined nodes")
    ok(len(set(set_names)) == len(set_names), "duplicate NodeSet names")
    surfaces = set()
    for s in mesh.findall("Surface"):
        ok(s.get("name") not in surfaces, f"duplicate Surface {s.get('name')}")
        surfaces.add(s.get("name"))
        ok(len(s) > 0, f"Surface {s.get('name')} is empty")
        for f in s:
            ok(f.tag == "quad4" and len(ints(f.text)) == 4 and set(ints(f.text)) <= nodes,
               f"Surface {s.get('name')}: facet {f.tag} {f.text}")
    pairs = set()
    for p in mesh.findall("SurfacePair"):
        pairs.add(p.get("name"))
        ok([c.tag for c in p] == ["primary", "secondary"], f"SurfacePair {p.get('name')} children {[c.tag for c in p]}")
        for c in p:
            ok(c.text in surfaces, f"SurfacePair {p.get('name')}: {c.tag} {c.text} is no Surface")
    # MeshDomains
    seen = {}
    for d in root.findall("./MeshDomains/*"):
        name = d.get("name")
        ok(d.tag in ("SolidDomain", "ShellDomain"), f"domain tag {d.tag}")
        ok(name in blocks, f"domain {name} names no Elements block")
        ok(d.get("mat") in mat_names, f"domain {name}: material {d.get('mat')} is not defined")
        ok(name not in seen, f"two domains for {name}")
        seen[name] = d
        if name in blocks:
            ok(DOMAIN_OF[blocks[name]] == d.tag, f"{blocks[name]} block {name} in a {d.tag}")
        if d.tag == "ShellDomain":
            h = float(d.findtext("shell_thickness", "0"))
            has_data = any(x.get("elem_set") == name and x.get("type") == "shell thickness"
                           for x in root.findall("./MeshData/ElementData"))
            ok(h > 0 or has_data, f"shell domain {name} has no thickness")
    ok(set(seen) == set(blocks), f"Elements blocks without a domain: {sorted(set(blocks) - set(seen))}")
    block_size = {b.get("name"): len(b) for b in mesh.findall("Elements")}
    for x in root.findall("./MeshData/ElementData"):
        ok(x.get("elem_set") in blocks, f"ElementData on unknown element set {x.get('elem_set')}")
        ok(x.get("name") is not None, "ElementData without name (refused by FEBio 4 readers that require it)")
        if x.get("type") == "mat_axis":
            lids = [int(e.get("lid")) for e in x]
            ok(sorted(lids) == list(range(1, block_size.get(x.get("elem_set"), -1) + 1)),
               f"mat_axis {x.get('name')}: lids do not cover {x.get('elem_set')}")
            a = np.array([[float(v) for v in e.findtext("a").split(",")] for e in x])
            d = np.array([[float(v) for v in e.findtext("d").split(",")] for e in x])
            ok(len(a) and np.allclose(np.linalg.norm(a, axis=1), 1, atol=1e-6) and
               np.allclose(np.linalg.norm(d, axis=1), 1, atol=1e-6) and np.abs(np.einsum("ij,ij->i", a, d)).max() < 1e-6,
               f"mat_axis {x.get('name')}: axes not unit and orthogonal")
    # Boundary: fixed rims and the leaflet-wall linear constraints.
    fixed, parents, children = set(), set(), set()
    for bc in root.findall("./Boundary/bc"):
        if bc.get("type") == "linear constraint":
            ok(set(bc.attrib) == {"type"}, f"linear constraint with attributes {sorted(bc.attrib)}")
            parent = int(bc.findtext("node", "0"))
            ok(parent in nodes and bc.findtext("dof") in ("x", "y", "z"), f"linear constraint on node {parent} "
               f"dof {bc.findtext('dof')}")
            parents.add(parent)
            w = 0.0
            for c in bc.findall("child_dof"):
                child = int(c.findtext("node", "0"))
                ok(child in nodes and c.findtext("dof") == bc.findtext("dof"), f"linear constraint child {child}")
                children.add(child)
                w += float(c.findtext("value", "nan"))
            ok(abs(w - 1) < 1e-9, f"linear constraint on node {parent}: weights sum to {w}")
            continue
        ok(bc.get("type") == "zero displacement", f"bc {bc.get('name')} type {bc.get('type')}")
        ok(bc.get("node_set") in set_names, f"bc {bc.get('name')}: node_set {bc.get('node_set')} undefined")
        for dof in ("x_dof", "y_dof", "z_dof"):
            ok(bc.findtext(dof) in ("0", "1"), f"bc {bc.get('name')}: {dof} {bc.findtext(dof)}")
        for st in mesh.findall("NodeSet"):
            if st.get("name") == bc.get("node_set"):
                fixed |= set(ints(st.text or ""))
    ok(not parents & children, "a linear constraint's parent node is another's child")
    ok(not parents & fixed, "a linear constraint's parent node is also fixed")
    ok(root.find("Contact") is None, "tied-elastic Contact: FEBio 4.11 found no contact pairs for it")
    # Loads
    controllers = {lc.get("id") for lc in root.findall("./LoadData/load_controller")}
    for sl in root.findall("./Loads/surface_load"):
        ok(sl.get("type") == "pressure" and sl.get("surface") in surfaces, f"surface_load {sl.get('name')}")
        ok(sl.find("pressure") is not None and sl.find("pressure").get("lc") in controllers,
           f"surface_load {sl.get('name')}: pressure without a defined load controller")
    return err


def elset_connectivity(inp, name):
    """Rows (1-based node ids) of the .inp element set `name`, through meshio's cell_sets."""
    sets = {k.upper(): v for k, v in inp.cell_sets.items()}
    rows = []
    for block, idx in zip(inp.cells, sets.get(name.upper(), [])):
        idx = np.asarray(idx, dtype=int)
        if idx.size:
            rows.extend(tuple(int(v) + 1 for v in r) for r in block.data[idx])
    return rows


def cross_check(root, inp, tag, solid):
    xyz = {int(n.get("id")): [float(v) for v in n.text.split(",")] for n in root.findall("./Mesh/Nodes/node")}
    pts = np.array([xyz[i + 1] for i in range(len(xyz))]) if len(xyz) == len(inp.points) else None
    expected = np.array(inp.points, dtype=float)
    if not solid and pts is not None:
        # Leaflet shells: FEBio's shell lies behind its nodes, so the .feb moves each leaflet
        # node half the thickness along FEBio's director (the unit sum of its shells' unit
        # facet normals) and the shell spans the .inp's mid-surface +- t/2.
        thick = {d.get("name"): float(d.find("shell_thickness").text) for d in root.findall("./MeshDomains/ShellDomain")}
        director = np.zeros_like(expected)
        owner = {}
        for block in root.findall("./Mesh/Elements"):
            if block.get("name") == "Wall":
                continue
            for e in block:
                q = [v - 1 for v in ints(e.text)]
                n = np.cross(expected[q[2]] - expected[q[0]], expected[q[3]] - expected[q[1]])
                n /= np.linalg.norm(n)
                for v in q:
                    director[v] += n
                    owner[v] = block.get("name")
        for v, name in owner.items():
            expected[v] += 0.5 * thick[name] * director[v] / np.linalg.norm(director[v])
    check(pts is not None and np.allclose(pts, expected, atol=1e-7),
          f"{tag}: feb node coordinates differ from the inp's (leaflet shells: moved t/2 along the director)")
    conn_of = {}
    for block in root.findall("./Mesh/Elements"):
        rows = [tuple(ints(e.text)) for e in block]
        if not solid and block.get("name") == "Wall":
            rows = [(r[0], r[3], r[2], r[1]) for r in rows]  # written reversed (module docstring)
        conn_of[block.get("name")] = rows
        ref = elset_connectivity(inp, COMPONENT_ELSET.get(block.get("name"), "?"))
        check(len(rows) == len(ref) and set(rows) == set(ref),
              f"{tag}: Elements {block.get('name')} ({len(rows)}) differ from inp ELSET {COMPONENT_ELSET.get(block.get('name'))} ({len(ref)})")
    check(set(conn_of) == set(COMPONENT_ELSET), f"{tag}: element blocks {sorted(conn_of)}")
    inp_sets = {k.lower(): set(int(v) + 1 for v in np.asarray(s).ravel()) for k, s in inp.point_sets.items()}
    feb_sets = {s.get("name"): set(ints(s.text)) for s in root.findall("./Mesh/NodeSet")}
    check(len(feb_sets) >= 20, f"{tag}: only {len(feb_sets)} NodeSets")
    for name, ids in feb_sets.items():
        check(inp_sets.get(name.lower()) == ids, f"{tag}: NodeSet {name} ({len(ids)}) differs from inp NSET "
              f"({len(inp_sets.get(name.lower(), ()))})")
    # Tie surfaces.
    tie = elset_connectivity(inp, "WALL_TIE")
    wall_faces = {frozenset(ints(f.text)) for f in root.findall("./Mesh/Surface[@name='wall_tie']/quad4")}
    want = {frozenset(r[:4]) for r in tie}
    check(len(tie) > 0 and wall_faces == want, f"{tag}: wall_tie has {len(wall_faces)} faces, inp WALL_TIE lumen faces {len(want)}")
    # Leaflet-wall coupling: every attachment node (every layer) constrained in x, y, z to nodes
    # of the wall's tie faces, at a point within the .inp *TIE's position tolerance.
    tie_nodes = set(v for r in tie for v in r[:4])
    tol = max(1.0, 2 * 1.8)
    cons = {}
    for bc in root.findall("./Boundary/bc[@type='linear constraint']"):
        kids = [(int(c.findtext("node")), float(c.findtext("value"))) for c in bc.findall("child_dof")]
        cons[(int(bc.findtext("node")), bc.findtext("dof"))] = kids
    worst = 0.0
    for k in range(3):
        att = feb_sets.get(f"leaflet{k}_attachment", set())
        for n in att:
            got = [cons.get((n, d)) for d in "xyz"]
            if not check(all(g is not None for g in got), f"{tag}: leaflet{k} attachment node {n} is not constrained"):
                continue
            check(all(c in tie_nodes for c, _ in got[0]), f"{tag}: node {n} constrained to nodes off the wall tie faces")
            target = sum(w * np.array(xyz[c]) for c, w in got[0])
            worst = max(worst, float(np.linalg.norm(np.array(xyz[n]) - target)))
    check(worst <= tol, f"{tag}: an attachment node is {worst:.3g} mm from its wall point (tolerance {tol})")
    return worst


def geometry_check(root, tag, known=False):
    xyz = {int(n.get("id")): [float(v) for v in n.text.split(",")] for n in root.findall("./Mesh/Nodes/node")}
    worst, degenerate = np.inf, 0
    worst_gauss = [np.inf]
    corners = [(0, 1, 3, 4), (1, 2, 0, 5), (2, 3, 1, 6), (3, 0, 2, 7), (4, 7, 5, 0), (5, 4, 6, 1), (6, 5, 7, 2),
               (7, 6, 4, 3)]
    for block in root.findall("./Mesh/Elements"):
        conn = np.array([ints(e.text) for e in block])
        x = np.array([[xyz[i] for i in row] for row in conn])
        if block.get("type") == "hex8":
            for c in corners:
                e = [x[:, c[k]] - x[:, c[0]] for k in (1, 2, 3)]
                det = np.einsum("ij,ij->i", np.cross(e[0], e[1]), e[2])
                worst = min(worst, float((det / np.prod([np.linalg.norm(v, axis=1) for v in e], axis=0)).min()))
            # FEBio checks det J at the 2 x 2 x 2 Gauss points (FEBio 4.11 stopped on 'Negative
            # jacobian detected during mesh initialization' where the corners were positive).
            g = 1 / np.sqrt(3)
            sgn = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1], [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]])
            for p in sgn * g:
                dN = np.array([[sgn[a, i] * np.prod([1 + sgn[a, j] * p[j] for j in range(3) if j != i]) / 8
                                for i in range(3)] for a in range(8)])  # 8 x 3
                J = np.einsum("eak,ai->eki", x, dN)
                worst_gauss[0] = min(worst_gauss[0], float(np.linalg.det(J).min()))
        else:
            area = np.linalg.norm(np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1]), axis=1)
            degenerate += int(np.count_nonzero(area <= 1e-12))
    if np.isfinite(worst):
        check(worst > 0, f"{tag}: a hex8 corner Jacobian is {worst} (FEBio would stop on a negative Jacobian)")
        check(worst_gauss[0] > 0, f"{tag}: a hex8 Gauss-point Jacobian is {worst_gauss[0]} (FEBio stops on it)",
              known=known)
    check(degenerate == 0, f"{tag}: {degenerate} degenerate quad4")
    return worst


def mutations(root):
    """Broken copies of a valid file, each of which the checker must refuse."""
    out = []
    r = copy.deepcopy(root)
    e = r.find("./Mesh/Elements/elem")
    e.text = ",".join(["999999999"] + e.text.split(",")[1:])
    out.append(("element on an undefined node", r))
    r = copy.deepcopy(root)
    r.find("./MeshDomains/*").set("mat", "no_such_material")
    out.append(("domain naming no material", r))
    r = copy.deepcopy(root)
    s = r.find("./Mesh/NodeSet")
    s.text += ",999999999"
    out.append(("node set on an undefined node", r))
    r = copy.deepcopy(root)
    d = r.find("./MeshDomains/ShellDomain")
    if d is not None:
        d.remove(d.find("shell_thickness"))
        out.append(("shell domain without thickness", r))
    r = copy.deepcopy(root)
    md = ET.SubElement(r, "MeshData")
    ET.SubElement(md, "ElementData", {"type": "shell thickness", "elem_set": "Wall"})
    out.append(("ElementData without name", r))
    r = copy.deepcopy(root)
    r.insert(0, r.find("Control"))
    out.append(("a section before Module", r))
    r = copy.deepcopy(root)
    r.find("Control").remove(r.find("./Control/solver"))
    out.append(("a Control without solver", r))
    r = copy.deepcopy(root)
    lc = r.find("./Boundary/bc[@type='linear constraint']")
    if lc is not None:
        lc.find("child_dof/node").text = "999999999"
        out.append(("a linear constraint on an undefined node", r))
    return out


def run_febio(febio, feb, tag, known=False):
    """FEBio on a copy in its own folder: exit 0 and NORMAL TERMINATION in the log."""
    with tempfile.TemporaryDirectory() as d:
        copy_path = os.path.join(d, "model.feb")
        shutil.copy(feb, copy_path)
        ok, why, _ = fe_solvers.solve(febio, copy_path)
        check(ok, f"{tag}: {why}", known=known)
        return ok


def aortic_check(root, tag):
    """The demo step's pressure surface faces the leaflets' aortic side: towards the outflow rim
    and the sinus wall (the sum of both components of the vector area is positive)."""
    xyz = {int(n.get("id")): np.array([float(v) for v in n.text.split(",")]) for n in root.findall("./Mesh/Nodes/node")}
    sets = {s.get("name"): ints(s.text) for s in root.findall("./Mesh/NodeSet")}
    c_in = np.mean([xyz[i] for i in sets["wall_inflow"]], axis=0)
    axis = np.mean([xyz[i] for i in sets["wall_outflow"]], axis=0) - c_in
    axis /= np.linalg.norm(axis)
    faces = [ints(f.text) for f in root.findall("./Mesh/Surface[@name='leaflets_aortic']/quad4")]
    n_leaflet = sum(len(b) for b in root.findall("./Mesh/Elements") if b.get("name") != "Wall")
    layers = 1 if root.find("./Mesh/Elements").get("type") == "quad4" else None
    score = 0.0
    for f in faces:
        x = [xyz[i] for i in f]
        area = np.cross(x[2] - x[0], x[3] - x[1])
        r = np.mean(x, axis=0) - c_in
        r -= (r @ axis) * axis
        score += area @ axis + area @ (r / np.linalg.norm(r))
    check(len(faces) > 0 and (layers is None or len(faces) == n_leaflet), f"{tag}: leaflets_aortic has {len(faces)} faces")
    check(score > 0, f"{tag}: the pressure surface faces the ventricle (score {score:.3g})")
    pressure = root.find("./Loads/surface_load[@type='pressure']")
    check(pressure is not None and pressure.get("surface") == "leaflets_aortic", f"{tag}: no pressure on leaflets_aortic")


def main():
    avm = sys.argv[1]
    febio = fe_solvers.executable(2)
    fixture = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "Data", "fe", "fitted_coarse_seed7_case0.vtp")
    solved = 0
    with tempfile.TemporaryDirectory() as tmp:
        tpl = os.path.join(tmp, "coarse.vtp")
        p = subprocess.run([avm, "template", "--out", tpl, "--wall-columns", "48", "--wall-rows-below", "4",
                            "--wall-rows-above", "6", "--leaflet-u", "15", "--leaflet-v", "7"], capture_output=True, text=True)
        check(p.returncode == 0, f"avm template failed: {p.stderr}")
        refused = 0
        for mesh_name, mesh in (("template", tpl), ("fitted", fixture)):
            for solid in (False, True):
                tag = f"{mesh_name} {'solid' if solid else 'shell'}"
                extra = ["--solid", "--layers", "2"] if solid else []
                stem = os.path.join(tmp, f"{mesh_name}_{'solid' if solid else 'shell'}")
                files = {"feb": stem + ".feb", "inp": stem + ".inp", "demo": stem + "_demo.feb"}
                for key, more in (("feb", []), ("inp", []), ("demo", ["--demo-step"])):
                    p = subprocess.run([avm, "export", "--mesh", mesh, "--out", files[key], *extra, *more],
                                       capture_output=True, text=True)
                    check(p.returncode == 0, f"{tag}: avm export {files[key]} failed: {p.stderr}")
                if not all(os.path.exists(f) for f in files.values()):
                    continue
                root = ET.parse(files["feb"]).getroot()
                demo = ET.parse(files["demo"]).getroot()
                errs = spec_errors(root) + spec_errors(demo)
                for e in errs:
                    check(False, f"{tag}: {e}")
                inp = meshio.read(files["inp"], file_format="abaqus")
                gap = cross_check(root, inp, tag, solid)
                known = False
                worst = geometry_check(root, tag, known)
                aortic_check(demo, tag)
                if febio:
                    solved += run_febio(febio, files["feb"], tag, known)
                print(f"{tag}: {len(root.findall('./Mesh/Nodes/node'))} nodes, "
                      f"{len(root.findall('./Mesh/Elements/elem'))} elements, {len(root.findall('./Mesh/NodeSet'))} node sets, "
                      f"{len(root.findall('./Boundary/bc'))} boundary conditions (coupling gap max {gap:.2g} mm): "
                      f"{'FEBio 4 reader rules and the .inp agree' if not errs else f'{len(errs)} rule(s) broken'}"
                      + (f"; min hex corner Jacobian {worst:.3f}" if np.isfinite(worst) else "")
                      + ("; FEBio ran it" if febio else ""))
                if mesh_name == "template":
                    for what, bad in mutations(demo):
                        caught = spec_errors(bad)
                        check(len(caught) > 0, f"{tag}: the checker accepted a file with {what}")
                        refused += bool(caught)
        # The fibre-reinforced leaflet material passes the rules too.
        hgo = os.path.join(tmp, "hgo.feb")
        p = subprocess.run([avm, "export", "--mesh", tpl, "--out", hgo, "--solid", "--layers", "1", "--leaflet-material", "hgo"],
                           capture_output=True, text=True)
        check(p.returncode == 0, f"hgo export failed: {p.stderr}")
        if os.path.exists(hgo):
            for e in spec_errors(ET.parse(hgo).getroot()):
                check(False, f"hgo: {e}")
        # The shell demo step above the load FEBio was seen to solve is written with a warning
        # (file and CLI; avm_fe.h AVM_FE_SHELL_DEMO_PRESSURE_SOLVED), and not below it.
        for pressure, warned in (("0.0107", True), ("1.07e-5", False)):
            demo = os.path.join(tmp, f"warn_{pressure}.feb")
            p = subprocess.run([avm, "export", "--mesh", tpl, "--out", demo, "--demo-step", "--pressure", pressure],
                               capture_output=True, text=True)
            text = open(demo).read() if os.path.exists(demo) else ""
            said = "deflect many thicknesses" in p.stdout, "WARNING: at" in text
            check(p.returncode == 0 and said == (warned, warned),
                  f"shell demo step at {pressure} MPa: CLI / file warning {said}, expected {warned}")
        print(f"broken copies refused: {refused}")
        print(f"FEBio: {febio} solved {solved} files" if febio else "FEBio not found: files not solved here "
              "(check_fe_cross_solver is skipped then)")
    return FAILURES.exit_code()


if __name__ == "__main__":
    sys.exit(main())
