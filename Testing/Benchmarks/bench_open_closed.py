#!/usr/bin/python3
"""Open or closed on fits and UNet-Disp predictions, two ways (issue 21; results/measure_predictions.md):
`avm measure`'s rule (closed when the widest axial passage between the leaflets is under 6 mm) and a
contact rule defined physically: per leaflet, the distance from its free edge's centre node (where the three
leaflets meet in a closed valve) to the nearest other leaflet's surface (each quad split into two triangles,
VTK's cell locator); the valve's gap is the largest of the three; closed iff it is <= 1.0 mm, avm_measure.h's
contact distance (about twice the leaflet thickness).

  /usr/bin/python3 Testing/Benchmarks/bench_open_closed.py --avm build/bin/avm --dir MEAS [--source fit ...]

MEAS is bench_measure.py's --out (familyF/case_XXXX with truth.json and the meshes SOURCE.vtk or .vtp).
Prints one Markdown row per source and family; writes MEAS/open_closed_raw.json.
"""
import argparse, glob, json, os, subprocess, sys
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "Resources", "Training"))
import avm_net_common as C  # noqa: E402

NU, NV, LU, LV = 144, 41, 69, 19
W = NU * NV
CONTACT = 1.0


def read_points(p):
    if p.endswith(".vtk"):
        return C.read_vtk_points(p)
    import vtk  # .vtp
    r = vtk.vtkXMLPolyDataReader(); r.SetFileName(p); r.Update()
    from vtk.util.numpy_support import vtk_to_numpy
    return vtk_to_numpy(r.GetOutput().GetPoints().GetData()).astype(np.float64)

def leaflet(x, k):
    return x[W + k * LU * LV: W + (k + 1) * LU * LV].reshape(LV, LU, 3)

def locator(g):
    import vtk
    pts = vtk.vtkPoints()
    for q in g.reshape(-1, 3):
        pts.InsertNextPoint(*q)
    cells = vtk.vtkCellArray()
    for v in range(LV - 1):
        for u in range(LU - 1):
            i = v * LU + u
            for tri in ((i, i + 1, i + LU + 1), (i, i + LU + 1, i + LU)):
                cells.InsertNextCell(3, tri)
    pd = vtk.vtkPolyData(); pd.SetPoints(pts); pd.SetPolys(cells)
    loc = vtk.vtkStaticCellLocator(); loc.SetDataSet(pd); loc.BuildLocator()
    return loc, pd


def min_dist(pts, loc):
    import vtk
    cp = [0.0, 0.0, 0.0]; cid = vtk.reference(0); sid = vtk.reference(0); d2 = vtk.reference(0.0)
    best = np.inf
    for p in pts:
        loc[0].FindClosestPoint(list(p), cp, cid, sid, d2)
        best = min(best, float(d2))
    return np.array([np.sqrt(best)])


def gap(x):
    """Per leaflet, the distance from its free edge's centre node (where the three leaflets meet in a closed
    valve) to the nearest other leaflet's surface; the valve's gap is the largest of the three."""
    locs = [locator(leaflet(x, k)) for k in range(3)]
    per = []
    for k in range(3):
        p = leaflet(x, k)[LV - 1, (LU - 1) // 2]
        per.append(min(float(min_dist([p], locs[j])[0]) for j in range(3) if j != k))
    return max(per), per


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--avm", required=True)
    ap.add_argument("--dir", required=True)
    ap.add_argument("--source", action="append", default=[], help="mesh stem (default fit, infer_shipped)")
    a = ap.parse_args()
    sources = a.source or ["fit", "infer_shipped"]
    out = []
    for fam in (1, 2):
        for d in sorted(glob.glob(os.path.join(a.dir, "family%d" % fam, "case_*"))):
            rec = dict(family=fam, case=os.path.basename(d),
                       truth_closed=json.load(open(os.path.join(d, "truth.json")))["measures"]["closed"])
            for src in sources:
                f = [p for p in (os.path.join(d, src + ".vtk"), os.path.join(d, src + ".vtp")) if os.path.exists(p)]
                if not f:
                    continue
                js = os.path.join(d, src + ".open_closed.json")
                r = subprocess.run([a.avm, "measure", "--mesh", f[0], "--json", js], capture_output=True, text=True)
                if r.returncode != 0:
                    rec[src] = dict(error=r.stderr.strip()[-200:])
                    continue
                m = json.load(open(js))
                g, per = gap(read_points(f[0]))
                rec[src] = dict(closed=m["closed"], opening=m["orifice_opening"], gap=g, gaps=per)
            out.append(rec)
    json.dump(out, open(os.path.join(a.dir, "open_closed_raw.json"), "w"), indent=0)
    rng = lambda v: ("%.1f-%.1f" % (min(v), max(v))) if v else "-"
    print("| source | family | closed read closed (6 mm passage) | open read open | passage closed / open (mm) | "
          "contact: closed read closed | contact: open read open | centre gap closed / open (mm) |")
    print("|---|---|---|---|---|---|---|---|")
    for src in sources:
        for fam in (1, 2):
            rs = [r for r in out if r["family"] == fam and "closed" in r.get(src, {})]
            cc = [r[src] for r in rs if r["truth_closed"]]
            oo = [r[src] for r in rs if not r["truth_closed"]]
            print("| %s | %d | %d/%d | %d/%d | %s / %s | %d/%d | %d/%d | %s / %s |" % (
                src, fam, sum(x["closed"] for x in cc), len(cc), sum(not x["closed"] for x in oo), len(oo),
                rng([x["opening"] for x in cc]), rng([x["opening"] for x in oo]),
                sum(x["gap"] <= CONTACT for x in cc), len(cc), sum(x["gap"] > CONTACT for x in oo), len(oo),
                rng([x["gap"] for x in cc]), rng([x["gap"] for x in oo])))


if __name__ == "__main__":
    main()
