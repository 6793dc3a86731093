#!/usr/bin/python3
"""The FEBio .feb export checked against the FEBio 4 input reader's rules, without FEBio.

No FEBio solver can run here (Debian has no FEBio package, PyPI is not reachable, and no
buildable FEBio source can be fetched), so this is the closest proof available, and it is
NOT a solve. What it checks, with Python's own XML parser (xml.etree) and meshio for the
Abaqus file, on shell and solid exports of the tests' coarse template and of a fitted mesh
(Testing/Data/fe/fitted_coarse_seed3_case0.vtp):

1. The rules of FEBio 4's reader for febio_spec 4.0 (read in FEBio's public sources:
   FEBioXML/FEBioImport.cpp BuildFileSectionMap and ReadFile, FEBioMeshSection4.cpp,
   FEBioMeshDomainsSection4.cpp, FEBioMeshDataSection4.cpp, FEBioContactSection4.cpp;
   FECore/FEShellDomain.cpp for the shell_thickness parameter):
   - root febio_spec, version "4.0"; the first section is Module; every top-level section is
     one the 4.0 map knows; Material and Mesh come before MeshDomains, MeshData after it;
   - Mesh holds only Nodes, Elements, NodeSet, Surface, Edge, ElementSet, SurfacePair,
     DiscreteSet; Elements have the required name (unique) and type, here hex8 or quad4 with
     8 or 4 node ids; node and element ids are unique; every id used is a defined node;
   - NodeSet: a leaf with a required, unique name and a comma list of defined nodes;
   - Surface: unique name, children quad4 (4 defined nodes); SurfacePair: primary and
     secondary name defined Surfaces;
   - MeshDomains: SolidDomain / ShellDomain whose name is an Elements block and whose mat is a
     Material name; hex8 blocks in SolidDomains, quad4 blocks in ShellDomains, every block in
     exactly one domain; a shell domain has shell_thickness > 0 (FEShellDomainNew's parameter);
   - MeshData ElementData, if any, names an existing element set and has a name (the 4.x
     readers that do not know type="shell thickness" require it);
   - Material: unique ids 1..n and names, type "isotropic elastic" with E > 0, 0 <= v < 0.5;
   - Boundary: bc type "zero displacement" on a defined node_set with x/y/z_dof 0 or 1;
   - Contact: contact type "tied-elastic" on a defined SurfacePair.
2. Against the Abaqus .inp export of the same mesh (read with meshio): the same node
   coordinates; each FEBio Elements block has exactly the connectivity of the .inp element set
   of that component (WALL, LEAFLET0..2); every NodeSet equals the .inp NSET of that name; the
   wall tie Surface is the lumen face of the .inp's WALL_TIE elements; each leaflet's
   attachment Surface (solids) consists of faces of that leaflet's elements whose nodes are all
   in its attachment node set, and covers every attachment node.
3. Geometry FEBio would need: every hex8 has positive Jacobians at its corners (FEBio and
   Abaqus share the hex8 node order), every quad4 is non-degenerate.
4. The checker can fail: broken copies of a valid file (a node id that does not exist, a domain
   naming no material, a shell domain without thickness, a NodeSet on an undefined node, an
   ElementData without name, a section before Module) must each be refused.

usage: check_feb_spec.py AVM_BINARY
"""
import copy
import os
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

import meshio
import numpy as np

FAILURES = []

# FEBio 4's section map for febio_spec 4.0 (FEBioImport::BuildFileSectionMap).
TOP_SECTIONS = {"Module", "Globals", "Output", "Control", "Material", "Mesh", "MeshDomains", "Include", "Initial",
                "Boundary", "Loads", "Contact", "Discrete", "Constraints", "Code", "MeshData", "LoadData", "Rigid",
                "Step", "MeshAdaptor"}
MESH_CHILDREN = {"Nodes", "Elements", "NodeSet", "Surface", "Edge", "ElementSet", "SurfacePair", "DiscreteSet"}
NODES_PER = {"hex8": 8, "quad4": 4}
DOMAIN_OF = {"hex8": "SolidDomain", "quad4": "ShellDomain"}
COMPONENT_ELSET = {"Wall": "WALL", "Leaflet0": "LEAFLET0", "Leaflet1": "LEAFLET1", "Leaflet2": "LEAFLET2"}


def check(cond, what, sink=None):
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
        ok(m.get("type") == "isotropic elastic", f"material {m.get('name')} type {m.get('type')}")
        E, v = float(m.findtext("E", "nan")), float(m.findtext("v", "nan"))
        ok(E > 0 and 0 <= v < 0.5, f"material {m.get('name')}: E {E}, v {v}")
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
            has_data = any(x.get("elem_set") == name for x in root.findall("./MeshData/ElementData"))
            ok(h > 0 or has_data, f"shell domain {name} has no thickness")
    ok(set(seen) == set(blocks), f"Elements blocks without a domain: {sorted(set(blocks) - set(seen))}")
    for x in root.findall("./MeshData/ElementData"):
        ok(x.get("elem_set") in blocks, f"ElementData on unknown element set {x.get('elem_set')}")
        ok(x.get("name") is not None, "ElementData without name (refused by FEBio 4 readers that require it)")
    # Boundary and Contact
    for bc in root.findall("./Boundary/bc"):
        ok(bc.get("type") == "zero displacement", f"bc {bc.get('name')} type {bc.get('type')}")
        ok(bc.get("node_set") in set_names, f"bc {bc.get('name')}: node_set {bc.get('node_set')} undefined")
        for dof in ("x_dof", "y_dof", "z_dof"):
            ok(bc.findtext(dof) in ("0", "1"), f"bc {bc.get('name')}: {dof} {bc.findtext(dof)}")
    for c in root.findall("./Contact/contact"):
        ok(c.get("type") == "tied-elastic", f"contact {c.get('name')} type {c.get('type')}")
        ok(c.get("surface_pair") in pairs, f"contact {c.get('name')}: surface_pair {c.get('surface_pair')} undefined")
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
    check(pts is not None and np.allclose(pts, inp.points, atol=1e-8), f"{tag}: feb and inp node coordinates differ")
    conn_of = {}
    for block in root.findall("./Mesh/Elements"):
        rows = [tuple(ints(e.text)) for e in block]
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
    if solid:
        for k in range(3):
            faces = [ints(f.text) for f in root.findall(f"./Mesh/Surface[@name='leaflet{k}_attachment_faces']/quad4")]
            att = feb_sets.get(f"leaflet{k}_attachment", set())
            elem_faces = set()
            for r in conn_of.get(f"Leaflet{k}", []):
                for f in ((0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)):
                    elem_faces.add(frozenset(r[i] for i in f))
            check(faces and all(frozenset(f) in elem_faces and set(f) <= att for f in faces),
                  f"{tag}: leaflet{k} attachment faces are not side faces of Leaflet{k} on its attachment nodes")
            check(set(v for f in faces for v in f) == att, f"{tag}: leaflet{k} attachment faces miss attachment nodes")


def geometry_check(root, tag):
    xyz = {int(n.get("id")): [float(v) for v in n.text.split(",")] for n in root.findall("./Mesh/Nodes/node")}
    worst, degenerate = np.inf, 0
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
        else:
            area = np.linalg.norm(np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1]), axis=1)
            degenerate += int(np.count_nonzero(area <= 1e-12))
    if np.isfinite(worst):
        check(worst > 0, f"{tag}: a hex8 corner Jacobian is {worst} (FEBio would stop on a negative Jacobian)")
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
    return out


def main():
    avm = sys.argv[1]
    fixture = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "Data", "fe", "fitted_coarse_seed3_case0.vtp")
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
                files = {}
                for fmt in ("feb", "inp"):
                    files[fmt] = os.path.join(tmp, f"{mesh_name}_{'solid' if solid else 'shell'}.{fmt}")
                    p = subprocess.run([avm, "export", "--mesh", mesh, "--format", fmt, "--out", files[fmt], *extra],
                                       capture_output=True, text=True)
                    check(p.returncode == 0, f"{tag}: avm export --format {fmt} failed: {p.stderr}")
                if not all(os.path.exists(f) for f in files.values()):
                    continue
                root = ET.parse(files["feb"]).getroot()
                errs = spec_errors(root)
                for e in errs:
                    check(False, f"{tag}: {e}")
                inp = meshio.read(files["inp"], file_format="abaqus")
                cross_check(root, inp, tag, solid)
                worst = geometry_check(root, tag)
                print(f"{tag}: {len(root.findall('./Mesh/Nodes/node'))} nodes, "
                      f"{len(root.findall('./Mesh/Elements/elem'))} elements, {len(root.findall('./Mesh/NodeSet'))} node sets, "
                      f"{len(root.findall('./Mesh/Surface'))} surfaces, {len(root.findall('./Contact/contact'))} contacts: "
                      f"{'FEBio 4 reader rules and the .inp agree' if not errs else f'{len(errs)} rule(s) broken'}"
                      + (f"; min hex corner Jacobian {worst:.3f}" if np.isfinite(worst) else ""))
                if mesh_name == "template":
                    for what, bad in mutations(root):
                        caught = spec_errors(bad)
                        check(len(caught) > 0, f"{tag}: the checker accepted a file with {what}")
                        refused += bool(caught)
        print(f"broken copies refused: {refused}")
    if FAILURES:
        print(f"{len(FAILURES)} check(s) failed")
        return 1
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
