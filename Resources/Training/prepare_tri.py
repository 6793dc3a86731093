#!/usr/bin/python3
"""Tri-mesh targets for the UNetGCN-TriMesh baselines (paper eqs. 2-4): per case and component,
points sampled uniformly (area-weighted) on the cohort's unstructured target surfaces with their
unit face normals. No correspondence with the template is used or stored.

  /usr/bin/python3 Resources/Training/prepare_tri.py --work WORK --out OUT [--points 4000]

Reads WORK/cohort/case_XXXX/{wall,leaflet0,leaflet1,leaflet2}.vtp (the surfaces `avm synth` wrote
and `avm fit` fitted) and WORK/npy/case_XXXX.npz (for the centre); writes OUT/case_XXXX.npz with
  points   (4, M, 3) float32, LPS mm minus the npz centre (component order = the template's
           ComponentId order: wall, leaflet0, leaflet1, leaflet2)
  normals  (4, M, 3) float32 unit normals of the sampled triangles, oriented like the template's
           quads (see `orient` below)
Training converts to a jittered crop k by subtracting that crop's offset from the centre.
"""
import argparse, glob, os, sys
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
COMPONENTS = ("wall", "leaflet0", "leaflet1", "leaflet2")   # template ComponentId 0..3


def read_tri(path):
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    r = vtk.vtkXMLPolyDataReader(); r.SetFileName(path); r.Update()
    tf = vtk.vtkTriangleFilter(); tf.SetInputData(r.GetOutput()); tf.Update()
    p = tf.GetOutput()
    if p.GetNumberOfPoints() == 0:
        raise SystemExit("%s: no points (unreadable or empty)" % path)
    pts = vtk_to_numpy(p.GetPoints().GetData()).astype(np.float64)
    tri = vtk_to_numpy(p.GetPolys().GetConnectivityArray()).reshape(-1, 3).astype(np.int64)
    return pts, tri


def sample(pts, tri, m, rng):
    a, b, c = pts[tri[:, 0]], pts[tri[:, 1]], pts[tri[:, 2]]
    cr = np.cross(b - a, c - a)
    area = 0.5 * np.linalg.norm(cr, axis=1)
    f = rng.choice(len(tri), size=m, p=area / area.sum())
    r1, r2 = rng.random(m), rng.random(m)
    s = np.sqrt(r1)
    x = (1 - s)[:, None] * a[f] + (s * (1 - r2))[:, None] * b[f] + (s * r2)[:, None] * c[f]
    n = cr[f] / (np.linalg.norm(cr[f], axis=1, keepdims=True) + 1e-30)
    return x, n


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--points", type=int, default=4000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--flip", default="", help="comma list of components whose target normals are flipped "
                    "(decided once by --check-orientation, see the model card)")
    ap.add_argument("--check-orientation", action="store_true",
                    help="print, per component, the sign agreement of target normals with the fitted quad "
                         "meshes' normals on a few cases (uses WORK/gt; only to fix the global convention)")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    flip = set(x for x in a.flip.split(",") if x)
    files = sorted(glob.glob(os.path.join(a.work, "npy", "case_*.npz")))
    if a.check_orientation:
        check(a, files[:6])
        return
    for f in files:
        case = os.path.basename(f)[:-4]
        out = os.path.join(a.out, case + ".npz")
        if os.path.exists(out):
            continue
        centre = np.load(f)["centre"]
        rng = np.random.default_rng([a.seed, int(case.split("_")[1])])
        P, Nn = [], []
        for comp in COMPONENTS:
            x, n = sample(*read_tri(os.path.join(a.work, "cohort", case, comp + ".vtp")), a.points, rng)
            if comp in flip:
                n = -n
            P.append(x - centre); Nn.append(n)
        np.savez(out + ".tmp.npz", points=np.stack(P).astype(np.float32), normals=np.stack(Nn).astype(np.float32))
        os.replace(out + ".tmp.npz", out)
    print("tri targets: %d cases in %s" % (len(files), a.out))


def check(a, files):
    """Global orientation convention only: the fraction of template nodes whose quad normal agrees
    in sign with the nearest target triangle normal, per component."""
    import torch
    import avm_net_common as C
    import avm_gcn as G
    from vtk.util.numpy_support import vtk_to_numpy
    import vtk
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "Templates", "avm_template_default.vtp"))
    r.Update()
    comp_cell = vtk_to_numpy(r.GetOutput().GetCellData().GetArray("ComponentId"))
    for f in files:
        case = os.path.basename(f)[:-4]
        nodes = C.read_vtk_points(os.path.join(a.work, "gt", case + ".vtk"))
        quads = C.read_vtk_quads(os.path.join(a.work, "gt", case + ".vtk"))
        nrm = G.quad_corner_normals(torch.from_numpy(nodes)[None], torch.from_numpy(quads))[0].numpy()
        comp = np.zeros(len(nodes), int)
        comp[quads.ravel()] = np.repeat(comp_cell, 4)
        rng = np.random.default_rng(0)
        line = []
        for k, name in enumerate(COMPONENTS):
            x, n = sample(*read_tri(os.path.join(a.work, "cohort", case, name + ".vtp")), a.points, rng)
            idx = np.nonzero(comp == k)[0]
            d, j = G.nn_sq(torch.from_numpy(nodes[idx]), torch.from_numpy(x))
            agree = float(np.mean(np.sum(nrm[idx] * n[j.numpy()], 1) > 0))
            line.append("%s %.2f" % (name, agree))
        print(case, "  ".join(line))


if __name__ == "__main__":
    main()
