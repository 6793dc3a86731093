#!/usr/bin/python3
"""FEBio reads the export's fibre directions: the leaflet material is stiffer along the fibres
than across them, by the ratio its constants predict.

1. `avm export --solid --layers 1 --leaflet-material hgo` of the coarse template: the
   Holzapfel-Gasser-Ogden material is written, every leaflet element's first material axis
   (MeshData mat_axis) runs along its grid row (circumferential) and its second along its
   column (radial), and FEBio reads and solves the file (no load).
2. A uniaxial test on one leaflet patch (a unit hex8 with that very material block, copied
   from the export, and the export's mat_axis element data layout): stretched by 10 % along x
   with symmetry planes at x = 0, y = 0, z = 0 (lateral faces free), once with the fibres
   along the stretch (a = x) and once across it (a = y). The Cauchy stress sx FEBio reports
   must match the incompressible uniaxial solution of the same strain energy (FEBio's
   FEHolzapfelGasserOgden: c/2 (I1 - 3) + k1/(2 k2) sum_i (exp(k2 E_i^2) - 1), E_i = kappa
   (I1 - 3) + (1 - 3 kappa)(I4i - 1), fibres at +-gamma from a, only in tension; bulk term
   k/2 ((J^2 - 1)/2 - ln J)) solved here for traction-free lateral faces, within 1 % in both
   directions, and so must the along/across ratio. If FEBio ignored mat_axis, both
   runs would give the same stress.
Without FEBio (argument 2, or febio4 on PATH) it prints SKIP and exits 77 (ctest: skipped).

usage: check_feb_fibres.py AVM_BINARY [FEBIO_EXECUTABLE]
"""
import os
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

import numpy as np

import fe_solvers

FAILURES = fe_solvers.Failures()
check = FAILURES.check
STRETCH = 1.10


def run_febio(febio, feb):
    ok, why, log = fe_solvers.solve(febio, feb)
    check(ok, why)
    return log if ok else ""


def cauchy_stress(F, m, e1, e2):
    """FEBio's HGO Cauchy stress (FEHolzapfelGasserOgden, uncoupled, its default volumetric
    model 'Abaqus (GOH)': U = k/2 ((J^2 - 1)/2 - ln J)) for deformation gradient F, fibres at
    +-gamma from the first material axis e1 in the plane of e1 and e2."""
    J = np.linalg.det(F)
    Fb = F * J ** (-1 / 3)
    b = Fb @ Fb.T
    C = Fb.T @ Fb
    I1 = np.trace(C)
    g = np.radians(m["gamma"])
    s = m["c"] * b
    for sign in (1, -1):
        ar = np.cos(g) * e1 + sign * np.sin(g) * e2
        a = Fb @ ar
        E = m["kappa"] * (I1 - 3) + (1 - 3 * m["kappa"]) * (ar @ C @ ar - 1)
        if E >= 0:
            s = s + (m["kappa"] * b + (1 - 3 * m["kappa"]) * np.outer(a, a)) * (2 * m["k1"] * E * np.exp(m["k2"] * E * E))
    dev = (s - np.trace(s) / 3 * np.eye(3)) / J
    return dev + 0.5 * m["k"] * (J - 1 / J) * np.eye(3)


def uniaxial_stress(m, fibres_along):
    """Cauchy stress along a stretch STRETCH in x of the block, lateral faces traction-free
    (Newton on the two lateral stretches); fibres along x, or along y (second axis -x, as in
    the patch model)."""
    x, y = np.eye(3)[0], np.eye(3)[1]
    e1, e2 = (x, y) if fibres_along else (y, -x)

    def lateral(l):
        sig = cauchy_stress(np.diag([STRETCH, l[0], l[1]]), m, e1, e2)
        return np.array([sig[1, 1], sig[2, 2]]), sig[0, 0]

    l = np.array([STRETCH ** -0.5, STRETCH ** -0.5])
    for _ in range(50):
        r, _ = lateral(l)
        if np.abs(r).max() < 1e-13:
            break
        jac = np.empty((2, 2))
        for j in range(2):
            dl = np.zeros(2)
            dl[j] = 1e-7
            jac[:, j] = (lateral(l + dl)[0] - lateral(l - dl)[0]) / 2e-7
        l = l - np.linalg.solve(jac, r)
    return lateral(l)[1]


def patch_model(material_xml, a, d):
    return f"""<?xml version="1.0" encoding="ISO-8859-1"?>
<febio_spec version="4.0">
  <Module type="solid"/>
  <Control>
    <analysis>STATIC</analysis>
    <time_steps>10</time_steps>
    <step_size>0.1</step_size>
    <output_level>OUTPUT_FINAL</output_level>
    <solver type="solid">
      <max_refs>25</max_refs>
      <qn_method type="full Newton"/>
    </solver>
  </Control>
  <Material>
{material_xml}
  </Material>
  <Mesh>
    <Nodes name="patch">
      <node id="1">0,0,0</node><node id="2">1,0,0</node><node id="3">1,1,0</node><node id="4">0,1,0</node>
      <node id="5">0,0,1</node><node id="6">1,0,1</node><node id="7">1,1,1</node><node id="8">0,1,1</node>
    </Nodes>
    <Elements type="hex8" name="Patch">
      <elem id="1">1,2,3,4,5,6,7,8</elem>
    </Elements>
    <NodeSet name="x0">1,4,5,8</NodeSet>
    <NodeSet name="x1">2,3,6,7</NodeSet>
    <NodeSet name="y0">1,2,5,6</NodeSet>
    <NodeSet name="z0">1,2,3,4</NodeSet>
  </Mesh>
  <MeshDomains>
    <SolidDomain name="Patch" mat="leaflet_hgo"/>
  </MeshDomains>
  <MeshData>
    <ElementData name="Patch_axes" type="mat_axis" elem_set="Patch">
      <elem lid="1"><a>{a}</a><d>{d}</d></elem>
    </ElementData>
  </MeshData>
  <Boundary>
    <bc name="sym_x" node_set="x0" type="zero displacement"><x_dof>1</x_dof><y_dof>0</y_dof><z_dof>0</z_dof></bc>
    <bc name="sym_y" node_set="y0" type="zero displacement"><x_dof>0</x_dof><y_dof>1</y_dof><z_dof>0</z_dof></bc>
    <bc name="sym_z" node_set="z0" type="zero displacement"><x_dof>0</x_dof><y_dof>0</y_dof><z_dof>1</z_dof></bc>
    <bc name="pull" node_set="x1" type="prescribed displacement">
      <dof>x</dof>
      <value lc="1">{STRETCH - 1}</value>
      <relative>0</relative>
    </bc>
  </Boundary>
  <LoadData>
    <load_controller id="1" name="ramp" type="loadcurve">
      <interpolate>LINEAR</interpolate>
      <points><pt>0,0</pt><pt>1,1</pt></points>
    </load_controller>
  </LoadData>
  <Output>
    <logfile>
      <element_data data="sx;sy;sz" delim=","/>
    </logfile>
  </Output>
</febio_spec>
"""


def main():
    avm = sys.argv[1]
    febio = fe_solvers.febio_or_skip(2)
    if not febio:
        return fe_solvers.SKIP
    with tempfile.TemporaryDirectory() as tmp:
        tpl = os.path.join(tmp, "coarse.vtp")
        p = fe_solvers.coarse_template(avm, tpl)
        check(p.returncode == 0, f"avm template: {p.stderr}")
        feb = os.path.join(tmp, "hgo.feb")
        p = subprocess.run([avm, "export", "--mesh", tpl, "--out", feb, "--solid", "--layers", "1", "--leaflet-material", "hgo"],
                           capture_output=True, text=True)
        if not check(p.returncode == 0, f"avm export --leaflet-material hgo: {p.stderr}"):
            return 1
        text = open(feb).read()
        root = ET.fromstring(text)
        mat = root.find("./Material/material[@type='Holzapfel-Gasser-Ogden']")
        if not check(mat is not None, "no Holzapfel-Gasser-Ogden material in the export"):
            return 1
        m = {k: float(mat.findtext(k)) for k in ("c", "k1", "k2", "kappa", "gamma", "k")}
        domains = {d.get("name"): d.get("mat") for d in root.findall("./MeshDomains/SolidDomain")}
        check(all(domains.get(f"Leaflet{k}") == mat.get("name") for k in range(3)), f"leaflet domains {domains}")
        # The exported axes: first along the row (q0 -> q1), second along the column, per element.
        xyz = {int(n.get("id")): np.array([float(v) for v in n.text.split(",")]) for n in root.findall("./Mesh/Nodes/node")}
        worst = 1.0
        for k in range(3):
            elems = root.find(f"./Mesh/Elements[@name='Leaflet{k}']")
            data = root.find(f"./MeshData/ElementData[@elem_set='Leaflet{k}']")
            axes = {int(e.get("lid")): e for e in data}
            for lid, el in enumerate(elems, start=1):
                v = [xyz[int(i)] for i in el.text.split(",")]
                mid = [(v[i] + v[4 + i]) / 2 for i in range(4)]
                row = (mid[1] - mid[0]) + (mid[2] - mid[3])
                col = (mid[3] - mid[0]) + (mid[2] - mid[1])
                a = np.array([float(x) for x in axes[lid].findtext("a").split(",")])
                d = np.array([float(x) for x in axes[lid].findtext("d").split(",")])
                worst = min(worst, abs(a @ row) / np.linalg.norm(row))
                check(d @ col > 0 and abs(a @ d) < 1e-6, f"leaflet{k} element {lid}: second axis not radial")
        check(worst > 0.999, f"leaflet first axes deviate from the rows (min cos {worst:.4f})")
        print(f"export: HGO c {m['c']} k1 {m['k1']} k2 {m['k2']} kappa {m['kappa']} gamma {m['gamma']} k {m['k']}; "
              f"leaflet first axes along the rows (min cos {worst:.5f})")
        check(bool(run_febio(febio, feb)), "FEBio did not solve the exported HGO solid")
        # The patch test with the exported material block: the default constants and a set
        # passed with --hgo (which must reach the file).
        hgo2 = os.path.join(tmp, "hgo2.feb")
        p = subprocess.run([avm, "export", "--mesh", tpl, "--out", hgo2, "--solid", "--layers", "1", "--leaflet-material",
                            "hgo", "--hgo", "c=0.02,k1=0.2,k2=5,kappa=0"], capture_output=True, text=True)
        check(p.returncode == 0, f"avm export --hgo: {p.stderr}")
        mat2 = ET.parse(hgo2).getroot().find("./Material/material[@type='Holzapfel-Gasser-Ogden']")
        m2 = {k: float(mat2.findtext(k)) for k in ("c", "k1", "k2", "kappa", "gamma", "k")}
        check((m2["c"], m2["k1"], m2["k2"], m2["kappa"], m2["k"]) == (0.02, 0.2, 5, 0, 20), f"--hgo constants in the file: {m2}")
        for mat_, m_ in ((mat, m), (mat2, m2)):
            patch_test(febio, tmp, mat_, m_)
    return FAILURES.exit_code()


def patch_test(febio, tmp, mat, m):
    """Uniaxial patch along and across the fibres with this exported material block."""
    tag = f"c {m['c']:g} k1 {m['k1']:g} k2 {m['k2']:g} kappa {m['kappa']:g}"
    if True:
        mat.set("id", "1")  # the patch's only material
        material_xml = ET.tostring(mat, encoding="unicode")
        stress = {}
        for name, a, d in (("along", "1,0,0", "0,1,0"), ("across", "0,1,0", "-1,0,0")):
            path = os.path.join(tmp, f"patch_{name}_{m['c']:g}.feb")
            open(path, "w").write(patch_model(material_xml, a, d))
            log = run_febio(febio, path)
            rec = log.split("Data = sx;sy;sz")[-1].splitlines()[1] if "Data = sx;sy;sz" in log else ""
            stress[name] = float(rec.split(",")[1]) if rec else float("nan")
        want = {"along": uniaxial_stress(m, True), "across": uniaxial_stress(m, False)}
        for name in ("along", "across"):
            err = abs(stress[name] - want[name]) / want[name]
            print(f"{tag}: fibres {name} the stretch: FEBio sx {stress[name]:.6g} MPa, predicted {want[name]:.6g} MPa "
                  f"({100 * err:.2f} %)")
            check(err < 0.01, f"fibres {name}: FEBio {stress[name]} vs predicted {want[name]}")
        ratio, ratio_want = stress["along"] / stress["across"], want["along"] / want["across"]
        print(f"{tag}: along/across at {100 * (STRETCH - 1):.0f} % stretch: FEBio {ratio:.4g}, predicted {ratio_want:.4g}")
        check(ratio > 1.5 and abs(ratio - ratio_want) / ratio_want < 0.01, f"ratio {ratio} vs {ratio_want}")


if __name__ == "__main__":
    sys.exit(main())
