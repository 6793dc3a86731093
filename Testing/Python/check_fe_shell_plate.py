#!/usr/bin/python3
"""The shell elements `avm export` writes bend as plate theory says, in FEBio and in CalculiX.

A minimal case that isolates the element formulation from the valve: a flat strip 10 mm x 2 mm,
0.4 mm thick (a leaflet's thickness), 10 x 2 quads of 1 mm, simply supported at both ends (one
end pinned, the other on a roller), a uniform pressure of 1e-5 MPa, E 2 MPa (the placeholder
material), nu 0 and 0.45. Beam theory: w_max = 5 p L^4 / (384 E t^3 / 12) = 0.1221 mm. The
element choices are read from what avm export writes for the tests' coarse template (the .feb's
ShellDomain type, the .inp's *ELEMENT TYPE), so the test fails when the writers change them.
Asserted: both within 3 % of beam theory. Printed for the record: FEBio's default quad4 shell
(fully integrated, locks in bending: about 4x too stiff here) and CalculiX's S4R (expanded into
a one-point C3D8R, which has only hourglass control against bending: about 10x too soft).
Without FEBio (argument 2, or febio4 on PATH) it prints SKIP and exits 77.

usage: check_fe_shell_plate.py AVM_BINARY [FEBIO_EXECUTABLE]
"""
import os
import re
import subprocess
import sys
import tempfile

import fe_solvers

L, W, T, NX, NY, E, P = 10.0, 2.0, 0.4, 10, 2, 2.0, 1e-5
BEAM = 5 * P * L ** 4 / (384 * E * T ** 3 / 12)
FAILURES = fe_solvers.Failures()
check = FAILURES.check


def grid():
    xyz = [(L * i / NX, W * j / NY) for j in range(NY + 1) for i in range(NX + 1)]
    quads = [(j * (NX + 1) + i, j * (NX + 1) + i + 1, (j + 1) * (NX + 1) + i + 1, (j + 1) * (NX + 1) + i)
             for j in range(NY) for i in range(NX)]
    return xyz, quads, [j * (NX + 1) for j in range(NY + 1)], [j * (NX + 1) + NX for j in range(NY + 1)]


def ids(nodes):
    return ",".join(str(v + 1) for v in nodes)


def write_feb(path, domain_type, nu):
    xyz, quads, left, right = grid()
    dtype = f' type="{domain_type}"' if domain_type else ""
    text = ['<?xml version="1.0" encoding="ISO-8859-1"?>', '<febio_spec version="4.0">', '<Module type="solid"/>',
            '<Control><analysis>STATIC</analysis><time_steps>1</time_steps><step_size>1</step_size>'
            '<solver type="solid"><max_refs>25</max_refs><dtol>0.001</dtol><etol>0.01</etol><rtol>0</rtol>'
            '<qn_method type="BFGS"><max_ups>10</max_ups></qn_method></solver></Control>',
            f'<Material><material id="1" name="m" type="isotropic elastic"><density>1</density><E>{E}</E><v>{nu}</v>'
            '</material></Material>', '<Mesh><Nodes name="all">']
    text += [f'<node id="{i + 1}">{x},{y},0</node>' for i, (x, y) in enumerate(xyz)]
    text += ['</Nodes><Elements type="quad4" name="plate">']
    text += [f'<elem id="{e + 1}">{ids(q)}</elem>' for e, q in enumerate(quads)]
    text += [f'</Elements><NodeSet name="left">{ids(left)}</NodeSet><NodeSet name="right">{ids(right)}</NodeSet>',
             '<Surface name="top">'] + [f'<quad4 id="{e + 1}">{ids(q)}</quad4>' for e, q in enumerate(quads)]
    text += ['</Surface></Mesh><MeshDomains>',
             f'<ShellDomain name="plate"{dtype} mat="m"><shell_thickness>{T}</shell_thickness></ShellDomain></MeshDomains>',
             '<Boundary><bc name="l" node_set="left" type="zero displacement"><x_dof>1</x_dof><y_dof>1</y_dof>'
             '<z_dof>1</z_dof></bc><bc name="r" node_set="right" type="zero displacement"><x_dof>0</x_dof>'
             '<y_dof>1</y_dof><z_dof>1</z_dof></bc></Boundary>',
             f'<Loads><surface_load type="pressure" surface="top"><pressure lc="1">{P}</pressure>'
             '<symmetric_stiffness>1</symmetric_stiffness><linear>0</linear><shell_bottom>0</shell_bottom></surface_load></Loads>',
             '<LoadData><load_controller id="1" type="loadcurve"><interpolate>LINEAR</interpolate><points><pt>0,0</pt>'
             '<pt>1,1</pt></points></load_controller></LoadData>',
             '<Output><logfile><node_data data="uz" delim=","/></logfile></Output></febio_spec>']
    open(path, "w").write("\n".join(text) + "\n")


def write_inp(path, element, nu):
    xyz, quads, left, right = grid()
    text = ["*NODE"] + [f"{i + 1}, {x}, {y}, 0" for i, (x, y) in enumerate(xyz)]
    text += [f"*ELEMENT, TYPE={element}, ELSET=PLATE"] + [f"{e + 1}, {ids(q).replace(',', ', ')}" for e, q in enumerate(quads)]
    text += ["*NSET, NSET=LEFT", ids(left), "*NSET, NSET=RIGHT", ids(right), "*NSET, NSET=ALLN, GENERATE", f"1, {len(xyz)}, 1",
             "*MATERIAL, NAME=M", "*ELASTIC", f"{E}, {nu}", "*SHELL SECTION, ELSET=PLATE, MATERIAL=M", f"{T}",
             "*BOUNDARY", "LEFT, 1, 3", "RIGHT, 2, 3", "*STEP", "*STATIC", "*DLOAD", f"PLATE, P, {P}",
             "*NODE PRINT, NSET=ALLN", "U", "*END STEP"]
    open(path, "w").write("\n".join(text) + "\n")


def febio_peak(febio, folder, stem):
    ok, _, log = fe_solvers.solve(febio, os.path.join(folder, stem + ".feb"))
    if not ok:
        return None
    values = [float(line.split(",")[1]) for line in log.split("Data = uz")[-1].splitlines()[1:] if line.count(",") == 1]
    return max(abs(v) for v in values) if values else None


def ccx_peak(folder, stem):
    if not fe_solvers.ccx_solve(folder, stem)[0]:
        return None
    w = []
    for line in open(os.path.join(folder, stem + ".dat")):
        f = line.split()
        if len(f) == 4 and f[0].isdigit():
            w.append(abs(float(f[3])))
    return max(w) if w else None


def main():
    avm = sys.argv[1]
    febio = fe_solvers.febio_or_skip(2)
    if not febio:
        return fe_solvers.SKIP
    if not fe_solvers.ccx_present(FAILURES):
        return 1
    with tempfile.TemporaryDirectory() as tmp:
        tpl = os.path.join(tmp, "coarse.vtp")
        fe_solvers.coarse_template(avm, tpl).check_returncode()
        for ext in ("feb", "inp"):
            subprocess.run([avm, "export", "--mesh", tpl, "--out", os.path.join(tmp, "valve." + ext)], capture_output=True,
                           check=True)
        domain = re.search(r'<ShellDomain name="Leaflet0"(?: type="([^"]+)")?', open(os.path.join(tmp, "valve.feb")).read())
        element = re.search(r"\*ELEMENT, TYPE=(\w+), ELSET=LEAFLET0", open(os.path.join(tmp, "valve.inp")).read())
        check(domain is not None and element is not None, "the exports name no leaflet shell domain / element type")
        if FAILURES:
            return 1
        ours = (domain.group(1) or "", element.group(1))
        print(f"avm export writes FEBio ShellDomain type '{ours[0] or 'default'}', CalculiX {ours[1]}; beam theory "
              f"w_max {BEAM:.4f} mm")
        for nu in (0.0, 0.45):
            for name, domain_type in ((ours[0], ours[0]), ("default quad4 (not written)", "")):
                stem = f"feb_{len(domain_type)}_{nu}"
                write_feb(os.path.join(tmp, stem + ".feb"), domain_type, nu)
                w = febio_peak(febio, tmp, stem)
                print(f"  nu {nu}: FEBio {name or 'default'}: w_max {w if w is None else round(w, 5)} mm")
                if name == ours[0]:
                    check(w is not None and abs(w / BEAM - 1) < 0.03, f"FEBio {name} (nu {nu}): {w} mm, beam theory {BEAM:.4f}")
            for element_type in dict.fromkeys((ours[1], "S4R")):
                stem = f"ccx_{element_type}_{nu}".replace(".", "_")
                write_inp(os.path.join(tmp, stem + ".inp"), element_type, nu)
                w = ccx_peak(tmp, stem)
                print(f"  nu {nu}: CalculiX {element_type}{'' if element_type == ours[1] else ' (not written)'}: "
                      f"w_max {w if w is None else round(w, 5)} mm")
                if element_type == ours[1]:
                    check(w is not None and abs(w / BEAM - 1) < 0.03, f"CalculiX {element_type} (nu {nu}): {w} mm, "
                          f"beam theory {BEAM:.4f}")
    return FAILURES.exit_code()


if __name__ == "__main__":
    sys.exit(main())
