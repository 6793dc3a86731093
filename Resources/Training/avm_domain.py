"""On-the-fly domain randomisation of UNet-Disp's training crops (train_unetdisp.py --domain-rand).

Each draw re-renders the CT around the crop from the case's own CT and labels, so that the network
cannot lean on one phantom's look. Work happens on a fine grid of (2 CROP - 1)^3 points at half the
crop spacing; the crop is every second point of it, i.e. exactly the crop's own voxel centres (the
C pipeline's trilinear point samples), so with every randomisation off a draw equals the plain crop.

Per draw (numpy Generator, seeded by the caller):
  pose          centre jitter and a rotation (as train_unetdisp.augmented_sample), plus a random
                smooth deformation of the scene: three sinusoidal displacement fields of wavelength
                40-90 mm and amplitude up to 1.5 mm each (--dr-wave-mm, --dr-deform-mm), and with
                --dr-scale S an anisotropic stretch of the scene about the crop centre (factors
                uniform in 1 +- S along three random orthogonal axes), so that one family's roots and
                leaflets are seen in other proportions; the ground-truth nodes move with it (inverse
                by fixed-point iteration).
  tissues       per-label HU shifts with soft (3-voxel box-filtered) label weights: blood to 200-600
                HU with a linear gradient up to 2 HU/mm, wall -60..+80, leaflets following the blood
                by 0.4-1.0 of its shift plus -100..+40, myocardium -40..+60, background -80..+60 HU.
  calcium       0-3 deposits of 500-2000 HU, radius 0.6-2.0 mm, on wall or leaflet voxels, each with
                streaks (an angular cosine of 6-12 periods in the axial plane, 20-120 HU, decaying over
                8-25 mm) and a dark beam-hardening halo (0-80 HU).
  neighbours    0-2 ellipsoids (5-20 mm semi-axes) of -100..600 HU in the background (chambers,
                vessels, fat or lung edges).
  scanner       Gaussian blur of 0.3-1.5 mm with a slice profile along S for a slice spacing of
                0.3-1.25 mm, then white noise topping the CT's own to 10-60 HU, then hu' = s hu + o
                (s in 1 +- 0.1, o in +- 50 HU).
"""
import numpy as np
import torch
import torch.nn.functional as F

import avm_net_common as C

BLOOD, WALL, MYO, CALCIUM, BG = 5, 1, 7, 6, 0
LEAFLETS = (2, 3, 4)


def attach_labels(cases, cohort_dir):
    """Load each case's labels.nii.gz (uint8) and its blood median HU into the case dicts."""
    import os
    import nibabel as nib
    for d in cases:
        lab = np.asarray(nib.load(os.path.join(cohort_dir, d["case"], "labels.nii.gz")).dataobj).astype(np.uint8)
        d["labels"] = lab
        ct = d["ct"][0, 0].numpy().transpose(2, 1, 0) + C.HU_OUTSIDE  # back to [i, j, k] HU
        d["blood_hu"] = float(np.median(ct[lab == BLOOD])) if np.any(lab == BLOOD) else 300.0
        d["m_inv"] = np.linalg.inv(d["m"][:3, :3])


def _rotation(rng, max_deg):
    axis = rng.normal(size=3); axis /= np.linalg.norm(axis)
    ang = np.deg2rad(rng.uniform(0.0, max_deg))
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(ang) * k + (1 - np.cos(ang)) * (k @ k)


class Deformation:
    """Smooth displacement x -> x + (S - I)(x - c) + sum_k A_k sin(w_k . (x - c) + phi_k) (mm).

    S is a symmetric stretch (eigenvalues uniform in 1 +- scale, random orthogonal axes; identity when
    scale is 0). The draws of the sinusoids come first so that scale 0 reproduces the earlier draws."""

    def __init__(self, rng, centre, on=True, amp_mm=1.5, wave_mm=(40.0, 90.0), scale=0.0):
        self.c = np.asarray(centre, dtype=np.float64)
        self.terms = []
        self.lin = None
        if on:
            for _ in range(3):
                w = rng.normal(size=3); w *= 2 * np.pi / rng.uniform(*wave_mm) / np.linalg.norm(w)
                a = rng.normal(size=3); a *= rng.uniform(0, amp_mm) / np.linalg.norm(a)
                self.terms.append((w, a, rng.uniform(0, 2 * np.pi)))
            if scale > 0:
                q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
                self.lin = q @ np.diag(rng.uniform(-scale, scale, size=3)) @ q.T

    def __call__(self, x):
        out = np.zeros_like(x)
        for w, a, phi in self.terms:
            out += np.sin((x - self.c) @ w + phi)[..., None] * a
        if self.lin is not None:
            out += (x - self.c) @ self.lin.T
        return out


def _blur(x, sig_vox):
    """Separable Gaussian blur of x [D, H, W] (torch) with per-axis sigma (voxels; (W, H, D) order)."""
    for axis, s in zip((2, 1, 0), sig_vox):
        if s < 0.2:
            continue
        r = int(np.ceil(3 * s))
        k = torch.exp(-0.5 * (torch.arange(-r, r + 1, dtype=torch.float32) / s) ** 2)
        k = k / k.sum()
        shape = [1, 1, 1, 1, 1]; shape[2 + axis] = 2 * r + 1
        pad = [0, 0, 0, 0, 0, 0]; pad[2 * (2 - axis)] = pad[2 * (2 - axis) + 1] = r
        x = F.conv3d(F.pad(x[None, None], pad, mode="replicate"), k.reshape(shape))[0, 0]
    return x


def randomised_sample(d, rng, a, identity=False):
    """One (crop [CROP^3] normalised, nodes [N, 3] crop-normalised) pair of case d."""
    n_f = 2 * C.CROP - 1
    h_f = C.HALF / (C.CROP - 1)  # fine spacing: half the crop's
    if identity:
        t, R = np.zeros(3), np.eye(3)
    else:
        t = rng.uniform(-a.aug_jitter_mm, a.aug_jitter_mm, size=3)
        R = _rotation(rng, a.aug_rot_deg)
    c = d["centre"] + t
    deform = Deformation(rng, c, on=not identity, amp_mm=getattr(a, "dr_deform_mm", 1.5),
                         wave_mm=tuple(getattr(a, "dr_wave_mm", (40.0, 90.0))), scale=getattr(a, "dr_scale", 0.0))
    g = (np.arange(n_f) - (n_f - 1) / 2.0) * h_f
    K, J, I = np.meshgrid(g, g, g, indexing="ij")
    local = np.stack([I, J, K], -1)                       # [k][j][i] fine points, crop axes, mm
    X = c + local @ R.T                                   # LPS before deformation
    P = X + deform(X)                                     # where the image is sampled
    # HU by grid_sample on the whole CT (zero padding = HU_OUTSIDE), nearest labels by index
    gpts = P.reshape(-1, 3) @ d["g_lin"].T + d["g_off"]
    hu = F.grid_sample(d["ct"], torch.from_numpy(gpts.reshape(1, n_f, n_f, n_f, 3)).float(), mode="bilinear",
                       padding_mode="zeros", align_corners=True)[0, 0] + C.HU_OUTSIDE
    if not identity:
        ijk = (P.reshape(-1, 3) - d["m"][:3, 3]) @ d["m_inv"].T
        dims = np.array(d["labels"].shape)
        li = np.clip(np.round(ijk).astype(np.int64), 0, dims - 1)
        lab = d["labels"][li[:, 0], li[:, 1], li[:, 2]].reshape(n_f, n_f, n_f)
        hu = _tissues(hu, lab, local, d, rng, h_f)
        hu = _calcium(hu, lab, local, rng, h_f)
        hu = _neighbours(hu, lab, local, rng)
        sig = rng.uniform(0.3, 1.5)
        slice_mm = rng.uniform(0.3, 1.25)
        sig_z = np.sqrt(sig ** 2 + (slice_mm / 2.355) ** 2)
        # the crop is rotated (<= AUG_ROT): the slice profile is applied along the crop's S axis
        hu = _blur(hu, (sig / h_f, sig / h_f, sig_z / h_f))
        sd = rng.uniform(10, 60)
        extra = np.sqrt(max(0.0, sd ** 2 - 20.0 ** 2))
        hu = hu + torch.from_numpy(rng.normal(0, extra, hu.shape).astype(np.float32))
        s = 1.0 + rng.uniform(-a.aug_int_scale, a.aug_int_scale)
        o = rng.uniform(-a.aug_int_offset, a.aug_int_offset)
        hu = s * hu + o
    x = torch.clamp((hu[::2, ::2, ::2] - C.HU_MIN) / (C.HU_MAX - C.HU_MIN), 0.0, 1.0) * 2.0 - 1.0
    # nodes: the point y of the scene shows at X with X + deform(X) = y
    y = d["nodes"][0].astype(np.float64) * C.HALF + d["centre"]
    p = y.copy()
    for _ in range(12):  # a contraction: the stretch (<= scale) plus the sinusoids' slope
        p = y - deform(p)
    u = ((p - c) @ R) / C.HALF
    return x.contiguous(), torch.from_numpy(u.astype(np.float32))


def _soft(lab, values):
    """Box-filtered (3^3) one-hot weight of the labels in `values`."""
    m = torch.from_numpy(np.isin(lab, values).astype(np.float32))
    return F.avg_pool3d(m[None, None], 3, stride=1, padding=1, count_include_pad=False)[0, 0]


def _tissues(hu, lab, local, d, rng, h_f):
    grad = rng.normal(size=3); grad *= rng.uniform(0, 2.0) / np.linalg.norm(grad)
    blood = rng.uniform(200, 600) + local @ grad - d["blood_hu"]
    db = torch.from_numpy(blood.astype(np.float32))
    leaf = db * rng.uniform(0.4, 1.0) + rng.uniform(-100, 40)
    out = hu + _soft(lab, [BLOOD]) * db + _soft(lab, list(LEAFLETS)) * leaf
    out = out + _soft(lab, [WALL]) * rng.uniform(-60, 80) + _soft(lab, [MYO]) * rng.uniform(-40, 60)
    out = out + _soft(lab, [BG]) * rng.uniform(-80, 60)
    return out


def _calcium(hu, lab, local, rng, h_f):
    cand = np.argwhere(np.isin(lab, [WALL] + list(LEAFLETS)))
    n = int(rng.integers(0, 4)) if len(cand) else 0
    for _ in range(n):
        q = cand[rng.integers(len(cand))]
        p0 = local[q[0], q[1], q[2]]
        r = rng.uniform(0.6, 2.0)
        dist = np.linalg.norm(local - p0, axis=-1)
        core = torch.from_numpy(np.clip((r + h_f / 2 - dist) / h_f, 0, 1).astype(np.float32))
        hu = hu * (1 - core) + core * rng.uniform(500, 2000)
        # streaks and a dark halo in the axial plane of the crop (radial distance rho, angle theta)
        dx, dy = local[..., 0] - p0[0], local[..., 1] - p0[1]
        rho = np.sqrt(dx ** 2 + dy ** 2) + 1e-6
        theta = np.arctan2(dy, dx)
        lam = rng.uniform(8, 25)
        streak = rng.uniform(20, 120) * np.cos(rng.integers(6, 13) * theta + rng.uniform(0, 2 * np.pi)) * np.exp(-rho / lam)
        halo = -rng.uniform(0, 80) * np.exp(-rho / (0.5 * lam))
        outside = dist > r + h_f
        hu = hu + torch.from_numpy(((streak + halo) * outside).astype(np.float32))
    return hu


def _neighbours(hu, lab, local, rng):
    bg = _soft(lab, [BG])
    for _ in range(int(rng.integers(0, 3))):
        c = rng.uniform(-25, 25, 3)
        r = rng.uniform(5, 20, 3)
        e = (((local - c) / r) ** 2).sum(-1)
        w = torch.from_numpy(np.clip((1.0 - e) * 4, 0, 1).astype(np.float32)) * bg
        hu = hu * (1 - w) + w * rng.uniform(-100, 600)
    return hu
