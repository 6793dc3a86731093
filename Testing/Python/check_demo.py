#!/usr/bin/python3
"""`avm demo` end to end, the README's first command without the setup: a fresh output folder gets the
generated case, the template, the fitted mesh and its evaluation, the network's prediction when a model
ships, and last the FE meshes (.inp, .feb, .vtu; shell and solid) and the measurements, each readable
by an independent reader (meshio for .inp and .vtu, ElementTree for .feb, json for the measurements),
with the same node and element counts across the three FE formats; a written solid must pass FEBio's
initialisation when febio4 is on PATH (fe_solvers.py).

  check_demo.py AVM
"""
import json, os, re, subprocess, sys, tempfile
import xml.etree.ElementTree as ET

import meshio
import numpy as np

import fe_solvers
from fit_guarantees import broken_guarantees

failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def inp_counts(path):
    """Nodes and elements of an Abaqus .inp by meshio (hexahedron / quad blocks summed)."""
    m = meshio.read(path, file_format="abaqus")
    return len(m.points), sum(len(b.data) for b in m.cells)


def feb_counts(path):
    root = ET.parse(path).getroot()
    check(root.tag == "febio_spec", "%s: root element febio_spec" % os.path.basename(path))
    mesh = root.find("Mesh")
    check(mesh is not None, "%s: has a Mesh section" % os.path.basename(path))
    nodes = sum(len(n.findall("node")) for n in mesh.findall("Nodes"))
    elems = sum(len(e.findall("elem")) for e in mesh.findall("Elements"))
    return nodes, elems


def main():
    avm = sys.argv[1]
    with tempfile.TemporaryDirectory(prefix="avm-check-demo-") as tmp:
        out = os.path.join(tmp, "demo")
        p = subprocess.run([avm, "demo", "--out", out], capture_output=True, text=True, timeout=600)
        check(p.returncode == 0, "avm demo exits 0 (rc %d; stderr tail: %s)" % (p.returncode, p.stderr[-300:]))
        if p.returncode != 0:
            return
        steps = [int(m) for m in re.findall(r"^\[(\d)/5\]", p.stderr, re.M)]
        check(steps == [1, 2, 3, 4, 5], "the five steps are announced in order on stderr (%s)" % steps)
        with open(os.path.join(out, "summary.txt")) as f:
            summary = f.read()
        check(summary == p.stdout, "summary.txt is what the demo printed")
        for name in ("template.vtp", "fitted.vtp", "evaluation.json", "measurements.json"):
            check(os.path.getsize(os.path.join(out, name)) > 0, name + " written")
        leftovers = [n for n in os.listdir(out) if "avm-tmp" in n]
        check(not leftovers, "no temporary files left (%s)" % leftovers)
        # The FE export and the measurements come last, after the network's step when there is one.
        fe_at = summary.find("FE shell:")
        check(fe_at > 0, "summary reports the FE shell")
        if "network:" in summary:
            check(summary.find("network:") < fe_at, "the network's prediction is reported before the FE export")
            check(os.path.getsize(os.path.join(out, "predicted.vtp")) > 0, "predicted.vtp written")
        check(summary.find("measurements:") > summary.find("FE solid:") > fe_at,
              "the solid export and then the measurements follow the shell")
        # The solid export owes a solid on every fit that meets the fit's guarantees (judged here
        # from the shell, which keeps the fitted nodes); on one that does not, it may refuse, naming
        # the surface cell.
        shell = meshio.read(os.path.join(out, "valve_shell.vtu"))
        broken = broken_guarantees(shell.points, np.concatenate([b.data for b in shell.cells]),
                                   np.concatenate(shell.cell_data["ComponentId"]))
        kinds = (("shell", "S4"), ("solid", "C3D8R"))
        if "FE solid: not written" in summary:
            check(bool(broken), "the solid export was written (the fit meets its guarantees)")
            check("surface cell" in summary or "surface node" in summary, "the solid refusal names the surface cell")
            print("note: the fit breaks its guarantees (%s), the solid was refused" % "; ".join(broken))
            kinds = kinds[:1]
        for kind, cell in kinds:
            inp = os.path.join(out, "valve_%s.inp" % kind)
            feb = os.path.join(out, "valve_%s.feb" % kind)
            vtu = os.path.join(out, "valve_%s.vtu" % kind)
            m = re.search(r"FE %s: .*\((\d+) nodes, (\d+) %s;" % (kind, cell), summary)
            check(m is not None, "summary gives the %s's node and element counts" % kind)
            if not m:
                continue
            want = (int(m.group(1)), int(m.group(2)))
            got_inp = inp_counts(inp)
            v = meshio.read(vtu)
            got_vtu = (len(v.points), sum(len(b.data) for b in v.cells))
            got_feb = feb_counts(feb)
            check(got_inp == want, "%s .inp read by meshio: %s nodes/elements, summary %s" % (kind, got_inp, want))
            check(got_vtu == want, "%s .vtu read by meshio: %s, summary %s" % (kind, got_vtu, want))
            check(got_feb == want, "%s .feb read by ElementTree: %s, summary %s" % (kind, got_feb, want))
            if kind == "solid":
                febio = fe_solvers.executable()
                if febio:
                    ok, why = fe_solvers.initialises(febio, feb)
                    check(ok, "FEBio initialises the demo's solid (its Jacobian check): %s" % (why or "yes"))
                else:
                    print("note: FEBio not on PATH: the demo's solid was not given to FEBio")
        with open(os.path.join(out, "measurements.json")) as f:
            meas = json.load(f)

        def numbers(o):
            if isinstance(o, dict):
                for x in o.values():
                    yield from numbers(x)
            elif isinstance(o, list):
                for x in o:
                    yield from numbers(x)
            elif isinstance(o, (int, float)) and not isinstance(o, bool):
                yield o
        vals = list(numbers(meas))
        check(len(vals) >= 20, "measurements.json holds the measures (%d numbers)" % len(vals))
        # A generated adult valve: the annulus diameter in the summary table is in a plausible range.
        m = re.search(r"annulus diameter min / max\s+([\d.]+) /\s+([\d.]+)", summary)
        check(m is not None and 15.0 < float(m.group(1)) <= float(m.group(2)) < 35.0,
              "annulus diameters plausible (%s)" % (m.groups(),) if m else "annulus diameters in the summary")
    if failures:
        print("%d check(s) failed" % len(failures))
        sys.exit(1)
    print("all checks passed")


if __name__ == "__main__":
    main()
