#!/usr/bin/python3
"""avm surfaces against the surfaces that generated the segmentation.

For generated cases (avm synth, noise-free surfaces, two seeds: the label map it writes) and
for a 3D Slicer .seg.nrrd written here from the same labels (named segments in two layers,
the leaflets overlapping nothing but stored apart from the wall), every extracted surface must
lie near its generating surface: distances from the extracted surface to the generating one
(exact point-to-triangle; VTK's Python reader, scipy) with mean <= MEAN_VOXELS and max <= MAX_VOXELS
voxels, and back from the generating surface to the extracted one (coverage; the leaflets'
mid-surface must reach the slab's rim and the commissure tips) with max <= COVER_VOXELS; each
leaflet one open sheet (one boundary loop), the wall a tube (two). avm fit on the extracted
surfaces with the case's curves, against avm fit on the generating surfaces themselves: mesh
within FIT_HAUSDORFF_MM of the generating surfaces, at most FIT_EXTRA_INVERTED more inverted
quads and a median aspect ratio at most FIT_ASPECT_RATIO times theirs. Bad segmentations are
refused with a message naming the file and the structure, nothing written.

usage: check_surfaces.py PATH/TO/avm
"""
import gzip
import json
import os
import sys
import tempfile

import nibabel
import numpy
import vtk
from scipy.spatial import cKDTree
from vtk.util.numpy_support import vtk_to_numpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from check_common import Failures, run  # noqa: E402

MEAN_VOXELS = 0.5          # extracted -> generating, mean
MAX_VOXELS = 2.0           # extracted -> generating, max (the wall's across a coronary ostium, bridged, included)
COVER_VOXELS = 2.0         # generating -> extracted, max (the sheets reach the slab's rim and the commissure tips)
FIT_HAUSDORFF_MM = 1.5
FIT_EXTRA_INVERTED = 5     # inverted quads a fit on the extracted surfaces may have beyond one on the generating ones
FIT_ASPECT_RATIO = 1.05    # its median aspect ratio over the generating fit's, at most
STRUCTURES = ["wall", "leaflet0", "leaflet1", "leaflet2"]


def read_surface(path):
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(path)
    r.Update()
    pd = r.GetOutput()
    xyz = vtk_to_numpy(pd.GetPoints().GetData()).astype(float)
    cells = vtk_to_numpy(pd.GetPolys().GetConnectivityArray()).reshape(-1, 3)
    return xyz, numpy.asarray(cells, int)


def point_triangle_distance(p, a, b, c):
    """Exact distances from points p (n,3) to triangles (a,b,c) (n,3 each), vectorised (Ericson 5.1.5)."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = (ab * ap).sum(1), (ac * ap).sum(1)
    bp = p - b
    d3, d4 = (ab * bp).sum(1), (ac * bp).sum(1)
    cp = p - c
    d5, d6 = (ab * cp).sum(1), (ac * cp).sum(1)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    denom = va + vb + vc
    denom = numpy.where(numpy.abs(denom) < 1e-300, 1e-300, denom)
    v, w = vb / denom, vc / denom
    q = a + ab * v[:, None] + ac * w[:, None]  # inside the face
    def seg(x, y):
        xy = y - x
        t = numpy.clip(((p - x) * xy).sum(1) / numpy.maximum((xy * xy).sum(1), 1e-300), 0, 1)
        return x + xy * t[:, None]
    inside = (va >= 0) & (vb >= 0) & (vc >= 0)
    best = numpy.where(inside, numpy.linalg.norm(p - q, axis=1), numpy.inf)
    for x, y in ((a, b), (b, c), (a, c)):
        best = numpy.minimum(best, numpy.linalg.norm(p - seg(x, y), axis=1))
    return best


def distances(points, surface, k=24):
    """Exact distance from each point to the triangle surface (candidates: k nearest triangle centroids)."""
    xyz, tri = surface
    cent = xyz[tri].mean(1)
    radius = numpy.linalg.norm(xyz[tri] - cent[:, None, :], axis=2).max()
    tree = cKDTree(cent)
    _, idx = tree.query(points, k=min(k, len(cent)))
    best = numpy.full(len(points), numpy.inf)
    for j in range(idx.shape[1]):
        t = tri[idx[:, j]]
        best = numpy.minimum(best, point_triangle_distance(points, xyz[t[:, 0]], xyz[t[:, 1]], xyz[t[:, 2]]))
    # a candidate set is exact when the k-th centroid is farther than best + the triangles' radius
    return best, radius


def sample(surface, n=20000, seed=0):
    xyz, tri = surface
    a, b, c = xyz[tri[:, 0]], xyz[tri[:, 1]], xyz[tri[:, 2]]
    area = 0.5 * numpy.linalg.norm(numpy.cross(b - a, c - a), axis=1)
    rng = numpy.random.default_rng(seed)
    pick = rng.choice(len(tri), size=n, p=area / area.sum())
    u, v = rng.random(n), rng.random(n)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    return a[pick] + (b[pick] - a[pick]) * u[:, None] + (c[pick] - a[pick]) * v[:, None]


def write_seg_nrrd(labels_path, out_path):
    """A Slicer-style .seg.nrrd: layer 0 the wall, layer 1 the three cusps (labels 1..3), gzip, RAS space."""
    img = nibabel.load(labels_path)
    lab = numpy.asarray(img.dataobj).astype(numpy.int32)
    layers = numpy.zeros((2,) + lab.shape, numpy.uint8)
    layers[0][lab == 1] = 1
    for k in range(3):
        layers[1][lab == 2 + k] = k + 1
    aff = img.affine  # RAS
    dirs = " ".join("(%r,%r,%r)" % tuple(aff[:3, i]) for i in range(3))
    names = [("Segment_1", "Aortic root wall", 1, 0), ("Segment_2", "Cusp 1", 1, 1),
             ("Segment_3", "Cusp 2", 2, 1), ("Segment_4", "Cusp 3", 3, 1)]
    header = ["NRRD0004", "type: unsigned char", "dimension: 4", "space: right-anterior-superior",
              "sizes: 2 %d %d %d" % lab.shape, "space directions: none " + dirs,
              "kinds: list domain domain domain", "encoding: gzip",
              "space origin: (%r,%r,%r)" % tuple(aff[:3, 3])]
    for i, (sid, name, value, layer) in enumerate(names):
        header += [f"Segment{i}_ID:={sid}", f"Segment{i}_Name:={name}", f"Segment{i}_LabelValue:={value}",
                   f"Segment{i}_Layer:={layer}", f"Segment{i}_Extent:=0 {lab.shape[0]-1} 0 {lab.shape[1]-1} 0 {lab.shape[2]-1}"]
    # voxel (i,j,k) of layer l at l + 2*(i + nx*(j + ny*k)): Fortran order over (l, i, j, k)
    data = gzip.compress(numpy.asfortranarray(layers.transpose(0, 1, 2, 3)).tobytes(order="F"))
    with open(out_path, "wb") as f:
        f.write(("\n".join(header) + "\n\n").encode())
        f.write(data)


def check_case(failures, avm, case, seg, out, voxel, label):
    run([avm, "surfaces", "--labels", seg, "--out", out, "--cut-curves", case, "--quiet", "--report", out + "/report.json"])
    report = json.load(open(out + "/report.json"))
    for s in STRUCTURES:
        got = read_surface(f"{out}/{s}.vtp")
        ref = read_surface(f"{case}/{s}.vtp")
        d, _ = distances(sample(got), ref)
        back, _ = distances(sample(ref), got)
        loops = report["structures"][s]["boundary_loops"]
        print(f"{label} {s}: extracted->generating mean {d.mean():.3f} max {d.max():.3f} mm; "
              f"generating->extracted mean {back.mean():.3f} max {back.max():.3f} mm; loops {loops}")
        limit = MAX_VOXELS * voxel
        if d.mean() > MEAN_VOXELS * voxel or d.max() > limit:
            failures.fail(f"{s}: extracted->generating mean {d.mean():.3f} max {d.max():.3f} mm (voxel {voxel:.3f})")
        if back.max() > COVER_VOXELS * voxel:
            failures.fail(f"{s}: the generating surface is up to {back.max():.3f} mm from the extracted one")
        if s != "wall" and loops != 1:
            failures.fail(f"{s}: {loops} boundary loops (one open sheet expected)")
    if report["structures"]["wall"]["boundary_loops"] != 2:
        failures.fail("the wall is not an open tube with two rims")


def quality(mesh):
    """Inverted quads (scaled Jacobian <= 0) and the median aspect ratio, by VTK's Verdict metrics."""
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(mesh)
    r.Update()
    out = {}
    for name, setter in (("sj", "SetQuadQualityMeasureToScaledJacobian"), ("aspect", "SetQuadQualityMeasureToAspectRatio")):
        q = vtk.vtkMeshQuality()
        q.SetInputData(r.GetOutput())
        getattr(q, setter)()
        q.Update()
        out[name] = vtk_to_numpy(q.GetOutput().GetCellData().GetArray("Quality"))
    return int((out["sj"] <= 0).sum()), float(numpy.median(out["aspect"]))


def check_fit(avm, case, out):
    surfaces = []
    for s in STRUCTURES:
        surfaces += [f"--{s}", f"{out}/{s}.vtp"]
    run([avm, "fit", "--case", case, *surfaces, "--out", f"{out}/fit.vtp", "--quiet"])
    run([avm, "fit", "--case", case, "--out", f"{out}/fit_generating.vtp", "--quiet"])
    run([avm, "evaluate", "--mesh", f"{out}/fit.vtp", "--case", case, "--json", f"{out}/eval.json"])
    e = json.load(open(f"{out}/eval.json"))
    return e, quality(f"{out}/fit.vtp"), quality(f"{out}/fit_generating.vtp")


def check_refusals(failures, avm, case, seg, tmp):
    """Bad segmentations: exit 1, a message naming the file and the structure, nothing written."""
    out = f"{tmp}/refused"
    bad_nrrd = f"{tmp}/noroot.seg.nrrd"
    text = open(seg, "rb").read()
    open(bad_nrrd, "wb").write(text.replace(b"Aortic root wall", b"Something else  "))
    truncated = f"{tmp}/truncated.seg.nrrd"
    open(truncated, "wb").write(text[: len(text) - 200])
    cases = [(["--labels", f"{case}/labels.nii.gz", "--map", "leaflet2=9"], ["labels.nii.gz", "label 9", "leaflet2"]),
             (["--labels", bad_nrrd], ["noroot.seg.nrrd", "wall"]),
             (["--labels", bad_nrrd, "--map", "wall=Cusp 9"], ["noroot.seg.nrrd", "Cusp 9"]),
             (["--labels", truncated], ["truncated.seg.nrrd", "gzip"]),
             (["--labels", f"{tmp}/missing.nii.gz"], ["missing.nii.gz"])]
    for args, words in cases:
        r = run([avm, "surfaces", *args, "--out", out, "--quiet"], expect=1)
        if not all(w in r.stderr for w in words):
            failures.fail(f"refusal of {args}: message {r.stderr.strip()!r} lacks {words}")
        if os.path.exists(out) and os.listdir(out):
            failures.fail(f"refusal of {args} left files in {out}: {os.listdir(out)}")


def main():
    avm = sys.argv[1]
    failures = Failures()
    with tempfile.TemporaryDirectory() as tmp:
        for seed in (3, 11):
            cohort = f"{tmp}/synth{seed}"
            run([avm, "synth", "--count", "1", "--seed", str(seed), "--noise", "0", "--triangles", "60000", "--out", cohort])
            case = f"{cohort}/case_0000"
            truth = json.load(open(f"{case}/truth.json"))
            voxel = max(truth["ct"]["spacing_mm"])
            check_case(failures, avm, case, f"{case}/labels.nii.gz", f"{tmp}/out{seed}", voxel, f"seed {seed} label map")
            if seed == 3:
                seg = f"{tmp}/case{seed}.seg.nrrd"
                write_seg_nrrd(f"{case}/labels.nii.gz", seg)
                check_case(failures, avm, case, seg, f"{tmp}/seg{seed}", voxel, f"seed {seed} .seg.nrrd")
                check_refusals(failures, avm, case, seg, tmp)
                for a, b in ((f"{tmp}/out{seed}", f"{tmp}/seg{seed}"),):
                    for s in STRUCTURES:
                        pa, pb = read_surface(f"{a}/{s}.vtp")[0], read_surface(f"{b}/{s}.vtp")[0]
                        if len(pa) != len(pb) or numpy.abs(pa - pb).max() > 1e-6:
                            failures.fail(f"{s}: the .seg.nrrd and the label map of the same labels differ")
            if seed == 3:
                e, (inv, aspect), (inv_ref, aspect_ref) = check_fit(avm, case, f"{tmp}/out{seed}")
                hd = {r: round(e["regions"][r]["hausdorff"], 3) for r in STRUCTURES + ["whole"]}
                print(f"seed {seed} avm fit on the extracted surfaces: Hausdorff to the generating ones {hd}; "
                      f"inverted {inv}, median aspect {aspect:.3f} (fit on the generating surfaces: {inv_ref}, {aspect_ref:.3f})")
                if hd["whole"] > FIT_HAUSDORFF_MM:
                    failures.fail(f"fit on the extracted surfaces: Hausdorff {hd['whole']:.3f} mm to the generating ones")
                if inv > inv_ref + FIT_EXTRA_INVERTED or aspect > FIT_ASPECT_RATIO * aspect_ref:
                    failures.fail(f"fit on the extracted surfaces: {inv} inverted quads, median aspect {aspect:.3f}")
    return failures.exit_code()


if __name__ == "__main__":
    sys.exit(main())
