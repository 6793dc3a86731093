"""A synthetic chest around a case's CT, for training and testing localisation on large fields of view.

The chest is a function of LPS position (mm), so the same scene can be evaluated on any grid:
the coarse localiser's 4 mm training grids and a benchmark's full 512 x 512 x 300 CT alike.
It is a crude phantom, not anatomy: an elliptic body (skin, a fat layer, soft tissue), two lungs
(-850 HU), a spine (vertebral bodies, cortical bone) with ribs, a descending aorta, a heart
(myocardium around blood-filled chambers) whose base holds the valve, and an ascending aorta
leaving the valve along the root axis. The case's own CT is blended in over its box with a weight
that falls from 1 to 0 over the box's outer MARGIN_MM, so no box edge shows.

    scene = ChestScene.random(rng, valve_centre, valve_axis, blood_hu)
    hu = scene.hu(points)              # (..., 3) LPS mm -> HU
    w = embed_weight(points, lo, hi)    # the case CT's weight
"""
import numpy as np

MARGIN_MM = 12.0


def embed_weight(p, lo, hi, margin=MARGIN_MM):
    """Weight of the case CT at LPS points p (..., 3): 1 deeper than margin inside the box [lo, hi],
    falling smoothly (cosine) to 0 at its faces, 0 outside."""
    d = np.minimum(np.asarray(p) - lo, hi - np.asarray(p)).min(-1)
    t = np.clip(d / margin, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * t)


def _ellipsoid(p, c, r, rot=None):
    q = np.asarray(p) - c
    if rot is not None:
        q = q @ rot
    return ((q / r) ** 2).sum(-1)


def _tube(p, a, b, radius):
    """Squared distance ratio of p to the segment a-b over radius (<= 1 inside)."""
    ab = b - a
    t = np.clip(((np.asarray(p) - a) @ ab) / (ab @ ab), 0.0, 1.0)
    q = a + t[..., None] * ab
    return ((np.asarray(p) - q) ** 2).sum(-1) / radius ** 2


class ChestScene:
    def __init__(self, **kw):
        self.__dict__.update(kw)

    @staticmethod
    def random(rng, valve_centre, valve_axis, blood_hu):
        v = np.asarray(valve_centre, dtype=np.float64)
        ax = np.asarray(valve_axis, dtype=np.float64)
        ax = ax / np.linalg.norm(ax)
        if ax[2] < 0:
            ax = -ax  # towards superior (outflow)
        # heart centre: below, left and anterior of the valve (the valve sits at its base)
        heart = v + np.array([rng.uniform(10, 30), rng.uniform(-30, -10), rng.uniform(-45, -25)])
        heart_r = np.array([rng.uniform(50, 65), rng.uniform(40, 55), rng.uniform(45, 60)])
        # chest centre: the heart lies left and anterior of the midline
        chest = heart + np.array([rng.uniform(-40, -15), rng.uniform(20, 45), rng.uniform(-10, 40)])
        body = np.array([rng.uniform(140, 175), rng.uniform(100, 125)])  # semi-axes L-R, A-P
        fat = rng.uniform(8, 25)
        lung_hu = rng.uniform(-900, -750)
        lungs = [chest + np.array([s * rng.uniform(55, 75), rng.uniform(-5, 15), rng.uniform(20, 40)]) for s in (-1, 1)]
        lung_r = [np.array([rng.uniform(45, 60), rng.uniform(60, 80), rng.uniform(90, 120)]) for _ in range(2)]
        spine = chest + np.array([rng.uniform(-5, 5), body[1] - rng.uniform(40, 55), 0.0])
        chambers = []
        for _ in range(rng.integers(2, 4)):
            off = rng.normal(0, 1, 3) * heart_r * 0.3
            chambers.append((heart + off, heart_r * rng.uniform(0.35, 0.55, 3)))
        arch_top = v + ax * rng.uniform(45, 70)
        desc = spine + np.array([rng.uniform(15, 30), rng.uniform(-35, -25), 0.0])
        return ChestScene(valve=v, axis=ax, heart=heart, heart_r=heart_r, chest=chest, body=body, fat=fat,
                          lung_hu=lung_hu, lungs=lungs, lung_r=lung_r, spine=spine, chambers=chambers,
                          arch_top=arch_top, desc=desc, blood_hu=float(blood_hu),
                          myo_hu=rng.uniform(60, 130), tissue_hu=rng.uniform(20, 60), fat_hu=rng.uniform(-120, -70),
                          bone_hu=rng.uniform(500, 1000), marrow_hu=rng.uniform(150, 300),
                          rib_gap=rng.uniform(18, 26), rib_phase=rng.uniform(0, 26))

    def hu(self, p):
        p = np.asarray(p, dtype=np.float64)
        rel = p - self.chest
        e = (rel[..., 0] / self.body[0]) ** 2 + (rel[..., 1] / self.body[1]) ** 2
        inner = (rel[..., 0] / (self.body[0] - self.fat)) ** 2 + (rel[..., 1] / (self.body[1] - self.fat)) ** 2
        out = np.full(p.shape[:-1], -1000.0)
        out = np.where(e <= 1, self.fat_hu, out)
        out = np.where(inner <= 1, self.tissue_hu, out)
        # ribs: thin elliptic rings just inside the fat layer, one every rib_gap mm along S
        ring = np.abs(np.sqrt(inner) - 0.93) < 0.025
        zr = np.mod(p[..., 2] - self.rib_phase, self.rib_gap) < 7.0
        out = np.where(ring & zr & (inner <= 1), self.bone_hu, out)
        for c, r in zip(self.lungs, self.lung_r):
            out = np.where((_ellipsoid(p, c, r) <= 1) & (inner <= 0.9), self.lung_hu, out)
        # spine: vertebral body (marrow in a cortical shell) and the descending aorta beside it
        sp = ((p[..., 0] - self.spine[0]) ** 2 + (p[..., 1] - self.spine[1]) ** 2) / 20.0 ** 2
        out = np.where(sp <= 1, self.bone_hu, out)
        out = np.where(sp <= 0.72, self.marrow_hu, out)
        da = ((p[..., 0] - self.desc[0]) ** 2 + (p[..., 1] - self.desc[1]) ** 2) / 12.0 ** 2
        out = np.where(da <= 1, self.blood_hu, out)
        # heart and chambers
        out = np.where(_ellipsoid(p, self.heart, self.heart_r) <= 1, self.myo_hu, out)
        for c, r in self.chambers:
            out = np.where(_ellipsoid(p, c, r) <= 1, self.blood_hu, out)
        # ascending aorta from the valve along its axis, the arch towards the descending aorta
        out = np.where(_tube(p, self.valve, self.arch_top, 14.0) <= 1, self.blood_hu, out)
        top = np.array([self.desc[0], self.desc[1], self.arch_top[2]])
        out = np.where(_tube(p, self.arch_top, top, 12.0) <= 1, self.blood_hu, out)
        return out
