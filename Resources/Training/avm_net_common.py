"""Conventions shared by the UNet-Disp data preparation, training, export and tests.

They are mirrored exactly in C (Logic/src/infer/avm_infer.c); change both or neither.

Volumes are numpy arrays in NIfTI voxel order vol[i, j, k]; network tensors are [k][j][i]
(D, H, W).  Geometry: LPS mm = M[:3,:3] @ (i, j, k) + M[:3, 3] with M = diag(-1,-1,1,1) @ sform.

Intensity:   n = clamp((hu - HU_MIN) / (HU_MAX - HU_MIN), 0, 1) * 2 - 1; outside the CT hu = HU_OUTSIDE.
Localiser:   patient space, never the voxel grid. The CT's cell box (the LPS-aligned bounding box of
             its voxel cells, continuous index -0.5 .. dims - 0.5) [lo, lo + E] is resampled
             trilinearly to LOC^3 points: sample t along LPS axis a sits at lo + (t + 0.5) E / LOC (for
             a CT stored in LPS order these are the index-box samples the first models were trained on).
             Its heat map (HEAT^3, same box) is soft-argmaxed: heat voxel t has the normalised
             coordinate u = -1 + (2 t + 1) / HEAT, and u maps back to lo + (u + 1) / 2 E.
             A windowed localiser (sidecar "window_mm" W) samples the box of size W centred on a
             given centre the same way (window_input).
Crop:        CROP^3 voxels at SPACING mm, axis-aligned in LPS: voxel (a, b, c) (a along L, b along P,
             c along S; tensor [c][b][a]) is at centre + SPACING * ((a, b, c) - (CROP - 1) / 2).
             Node coordinates in the crop: u = (x - centre) / HALF with HALF = SPACING * (CROP - 1) / 2,
             so u = -1 / +1 are the first / last voxel centres (grid_sample align_corners=True).
"""
import re
import numpy as np

HU_MIN, HU_MAX, HU_OUTSIDE = -500.0, 1200.0, -1000.0
LOC, HEAT = 32, 8
CROP, SPACING = 32, 1.875
HALF = SPACING * (CROP - 1) / 2.0


def cohort_split(info):
    out = {}
    for name, cases in info["splits"].items():
        for c in cases:
            out[c if isinstance(c, str) else "case_%04d" % int(c)] = name
    return out


def read_ct_lps(path):
    import nibabel as nib
    im = nib.load(path)
    vol = np.asanyarray(im.dataobj).astype(np.float32)
    s = im.header.get_sform() if int(im.header["sform_code"]) > 0 else im.header.get_qform()
    m = np.diag([-1.0, -1.0, 1.0, 1.0]) @ s
    return vol, m


def read_vtk_points(path):
    """POINTS of a legacy binary VTK file written by avm_quadmesh_write (big-endian)."""
    b = open(path, "rb").read()
    m = re.search(rb"\nPOINTS (\d+) (\w+)\n", b)
    n = int(m.group(1))
    dt = ">f8" if m.group(2) == b"double" else ">f4"
    return np.frombuffer(b, dtype=dt, count=3 * n, offset=m.end()).reshape(n, 3).astype(np.float64)


def read_vtk_quads(path):
    b = open(path, "rb").read()
    m = re.search(rb"\nPOLYGONS (\d+) (\d+)\nOFFSETS vtktypeint64\n", b)
    no, nc = int(m.group(1)), int(m.group(2))
    off = np.frombuffer(b, dtype=">i8", count=no, offset=m.end())
    m2 = re.search(rb"\nCONNECTIVITY vtktypeint64\n", b[m.end():])
    conn = np.frombuffer(b, dtype=">i8", count=nc, offset=m.end() + m2.end())
    assert np.all(np.diff(off) == 4), "not a pure quad mesh"
    return conn.reshape(-1, 4).astype(np.int64)


def neighbour_edges(quads):
    """Unique undirected edges of the quads (the template neighbours N(i) of eq. 1)."""
    e = np.concatenate([quads[:, [0, 1]], quads[:, [1, 2]], quads[:, [2, 3]], quads[:, [3, 0]]])
    e = np.sort(e, axis=1)
    return np.unique(e, axis=0)


def normalise(hu):
    return np.clip((hu - HU_MIN) / (HU_MAX - HU_MIN), 0.0, 1.0) * 2.0 - 1.0


def trilinear(vol, ijk, outside):
    """vol[i,j,k] at continuous indices ijk (..., 3), as avm_volume_sample_lps: outside
    [0, dims-1] on any axis gives `outside`."""
    dims = np.array(vol.shape)
    ijk = np.asarray(ijk, dtype=np.float64)
    inside = np.all((ijk >= 0) & (ijk <= dims - 1), axis=-1)
    base = np.clip(np.floor(ijk).astype(np.int64), 0, dims - 2)
    f = ijk - base
    out = np.zeros(ijk.shape[:-1])
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                w = (f[..., 0] if dx else 1 - f[..., 0]) * (f[..., 1] if dy else 1 - f[..., 1]) * \
                    (f[..., 2] if dz else 1 - f[..., 2])
                out += w * vol[np.clip(base[..., 0] + dx, 0, dims[0] - 1), np.clip(base[..., 1] + dy, 0, dims[1] - 1),
                               np.clip(base[..., 2] + dz, 0, dims[2] - 1)]
    return np.where(inside, out, outside)


def cell_box(m, shape):
    """LPS-aligned bounding box (lo, hi) of the voxel cells of a volume of this shape and LPS matrix m."""
    dims = np.array(shape, dtype=np.float64)
    corners = np.array([[(dims[a] - 0.5) if (c >> a) & 1 else -0.5 for a in range(3)] for c in range(8)])
    p = corners @ np.asarray(m)[:3, :3].T + np.asarray(m)[:3, 3]
    return p.min(0), p.max(0)


def grid_input(vol, m, origin, step, n):
    """Normalised trilinear samples at origin + step * (a, b, c), [c][b][a] order (n points per axis)."""
    ax = [origin[a] + step[a] * np.arange(n) for a in range(3)]
    Cc, B, A = np.meshgrid(ax[2], ax[1], ax[0], indexing="ij")
    lps = np.stack([A, B, Cc], -1)
    ijk = np.einsum("ab,...b->...a", np.linalg.inv(np.asarray(m)[:3, :3]), lps - np.asarray(m)[:3, 3])
    return normalise(trilinear(vol, ijk, HU_OUTSIDE)).astype(np.float32)


def localiser_input(vol, m=None):
    """[LOC][LOC][LOC] ([c][b][a], LPS axes) normalised intensities over the CT's cell box.
    m None: the identity (the index box, as the first data preparation used)."""
    m = np.eye(4) if m is None else m
    lo, hi = cell_box(m, vol.shape)
    step = (hi - lo) / LOC
    return grid_input(vol, m, lo + 0.5 * step, step, LOC)


def window_box(m, shape, centre, window):
    """The localiser window as avm_localise.c places it: size min(window, the CT's cell box) per
    axis, centred on centre but moved inwards until it lies in the cell box. Returns (mid, size)."""
    lo, hi = cell_box(m, shape)
    w = np.minimum(np.asarray(window, dtype=np.float64), hi - lo)
    mid = np.minimum(np.maximum(np.asarray(centre, dtype=np.float64), lo + 0.5 * w), hi - 0.5 * w)
    return mid, w


def window_input(vol, m, centre, window, n=LOC):
    """[n]^3 normalised intensities over the window (window_box) around centre, and (mid, size)."""
    mid, w = window_box(m, vol.shape, centre, window)
    step = w / n
    return grid_input(vol, m, mid - step * 0.5 * (n - 1), step, n), mid, w


def lps_to_loc_norm(p, m, shape):
    lo, hi = cell_box(m, shape)
    return 2.0 * (np.asarray(p) - lo) / (hi - lo) - 1.0


def loc_norm_to_lps(u, m, shape):
    lo, hi = cell_box(m, shape)
    return lo + (np.asarray(u) + 1.0) / 2.0 * (hi - lo)


def heat_coords():
    """(HEAT^3, 3) normalised (u_i, u_j, u_k) of the heat-map voxels in tensor order [k][j][i]."""
    t = -1.0 + (2.0 * np.arange(HEAT) + 1.0) / HEAT
    K, J, I = np.meshgrid(t, t, t, indexing="ij")
    return np.stack([I, J, K], -1).reshape(-1, 3)


def crop(vol, m, centre, R=None):
    """[CROP][CROP][CROP] ([c][b][a]) normalised crop around centre (LPS); with R (3 x 3, columns the
    frame axes in LPS: a frame model's crop, avm_frame.py) voxel v sits at centre + R v."""
    t = (np.arange(CROP) - (CROP - 1) / 2.0) * SPACING
    C_, B, A = np.meshgrid(t, t, t, indexing="ij")
    v = np.stack([A, B, C_], -1)
    lps = (v if R is None else v @ np.asarray(R).T) + np.asarray(centre)
    ijk = np.einsum("ab,...b->...a", np.linalg.inv(m[:3, :3]), lps - m[:3, 3])
    return normalise(trilinear(vol, ijk, HU_OUTSIDE)).astype(np.float32)


def lps_to_crop_norm(x, centre):
    return (np.asarray(x) - np.asarray(centre)) / HALF


def crop_norm_to_lps(u, centre):
    return np.asarray(u) * HALF + np.asarray(centre)


def coarse_input(vol, m, spacing, stride):
    """The coarse localiser's input (avm_localise.c): the CT's cell box on a grid of `spacing` mm,
    n = ceil(extent / spacing) rounded up to a multiple of stride per axis, centred on the box; each
    point the mean of the voxels whose centres lie in its spacing-cube, the trilinear value at the
    point for a cube holding none. Returns (normalised [n2][n1][n0] float32, origin, n)."""
    lo, hi = cell_box(m, vol.shape)
    n = np.maximum(1, np.ceil((hi - lo) / spacing - 1e-9).astype(int))
    n = (n + stride - 1) // stride * stride
    origin = 0.5 * (lo + hi) - spacing * 0.5 * (n - 1)
    ijk = np.stack(np.meshgrid(*[np.arange(s) for s in vol.shape], indexing="ij"), -1).reshape(-1, 3)
    g = (ijk @ np.asarray(m)[:3, :3].T + np.asarray(m)[:3, 3] - origin) / spacing + 0.5
    ok = np.all((g >= 0) & (g < n), -1)
    q = np.floor(g[ok]).astype(np.int64)
    flat = (q[:, 2] * n[1] + q[:, 1]) * n[0] + q[:, 0]
    s = np.bincount(flat, weights=vol.reshape(-1)[ok].astype(np.float64), minlength=int(np.prod(n)))
    k = np.bincount(flat, minlength=int(np.prod(n)))
    out = np.where(k > 0, s / np.maximum(k, 1), 0.0).reshape(n[2], n[1], n[0])
    empty = k.reshape(n[2], n[1], n[0]) == 0
    if np.any(empty):
        c, b, a = np.nonzero(empty)
        p = origin + spacing * np.stack([a, b, c], -1)
        ijk = np.einsum("ab,...b->...a", np.linalg.inv(np.asarray(m)[:3, :3]), p - np.asarray(m)[:3, 3])
        out[empty] = trilinear(vol, ijk, HU_OUTSIDE)
    return normalise(out).astype(np.float32), origin, n
