"""One CT written again in another storage: NIfTI from an LPS matrix, voxel axes permuted and
flipped (the same image), and a trilinear resampling onto a rotated or shifted grid (new samples).
Shared by check_infer_orientations.py and Testing/Benchmarks/bench_generalisation.py.

A volume is vol[i, j, k] with LPS = m @ (i, j, k, 1): m is a 4 x 4 matrix whose 3 x 3 block holds
the voxel axes scaled by the spacing."""
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TRAINING = os.path.join(HERE, "..", "..", "Resources", "Training")
if TRAINING not in sys.path:
    sys.path.insert(0, TRAINING)
import avm_net_common as C  # noqa: E402


def save_nifti(path, data, m_lps):
    """data[i,j,k] with LPS = m_lps @ (i,j,k,1) as NIfTI (RAS sform and qform); returns path."""
    import nibabel as nib
    ras = np.diag([-1.0, -1.0, 1.0, 1.0]) @ m_lps
    im = nib.Nifti1Image(np.ascontiguousarray(data), ras)
    im.set_sform(ras, 1)
    im.set_qform(ras, 1)
    nib.save(im, path)
    return path


def permuted(vol, m, perm, flips):
    """The same image with voxel axes permuted (new axis a = old axis perm[a]) then flipped
    (flips[a] true: axis a reversed); returns (volume, matrix)."""
    v = np.transpose(vol, perm)
    mm = np.eye(4)
    mm[:3, :3] = m[:3, :3][:, perm]
    mm[:3, 3] = m[:3, 3]
    for a in range(3):
        if flips[a]:
            v = np.flip(v, a)
            mm[:3, 3] = mm[:3, 3] + mm[:3, a] * (v.shape[a] - 1)
            mm[:3, a] = -mm[:3, a]
    return v, mm


def rotation(axis, deg):
    """The 3 x 3 rotation by deg degrees about axis (Rodrigues' formula)."""
    axis = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    a = np.deg2rad(deg)
    return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * (k @ k)


def resampled(vol, m, rot, shift_vox=0.0, cover=False):
    """vol resampled (trilinear, HU_OUTSIDE outside, rounded to int16) onto a grid of the same
    spacing whose axes are rot @ (the old axes), centred on the same point, shifted by shift_vox
    voxels; its shape is vol's, or with cover the smallest that holds the whole of the old grid's
    box. Computed one k slice at a time (a whole chest CT would not fit in memory at once)."""
    dims = np.array(vol.shape, dtype=np.float64)
    sp = np.linalg.norm(m[:3, :3], axis=0)
    centre = m[:3, :3] @ ((dims - 1) / 2) + m[:3, 3]
    axes = rot @ (m[:3, :3] / sp)
    shape = tuple(vol.shape)
    if cover:  # the old box's half extents along the new axes
        half = np.abs(axes.T @ (m[:3, :3] / sp)) @ (dims * sp / 2)
        shape = tuple(int(np.ceil(2 * half[a] / sp[a])) + 1 for a in range(3))
    nd = np.array(shape, dtype=np.float64)
    mm = np.eye(4)
    mm[:3, :3] = axes * sp
    mm[:3, 3] = centre - mm[:3, :3] @ ((nd - 1) / 2 - shift_vox)
    out = np.empty(shape, dtype=np.int16)
    minv = np.linalg.inv(m[:3, :3])
    for k in range(shape[2]):
        g = np.stack(np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), [k], indexing="ij"), -1)
        g = g.reshape(-1, 3).astype(np.float64)
        ijk = (g @ mm[:3, :3].T + mm[:3, 3] - m[:3, 3]) @ minv.T
        out[:, :, k] = np.round(C.trilinear(vol, ijk, C.HU_OUTSIDE)).reshape(shape[0], shape[1]).astype(np.int16)
    return out, mm
