#!/usr/bin/python3
"""Train the two localisers `avm infer` runs on a CT of any field of view (issue 18).

  /usr/bin/python3 Resources/Training/train_localisers.py --cohort WORK/cohort --out Resources/Models \
      [--init-fine Resources/Models/avm_unetdisp_weights.pt] [--coarse-steps 1500] [--fine-steps 1500]

Both see only patient-space grids (avm_net_common.py, mirrored in Logic/src/infer/avm_localise.c):
  coarse  the whole CT's cell box on an 8 mm grid (cell means), padded to a multiple of 2 and centred
          on the box; fully convolutional (no normalisation layer, so any size runs the same weights),
          heat map at stride 2 (16 mm), soft-argmax over the whole CT. (8 mm, not 4: a training step
          costs an eighth, which is what this shared machine allowed.)
  fine    32^3 trilinear samples over a fixed WINDOW_MM LPS box around the previous centre, kept
          inside the CT (shrunk to it along an axis where the CT is shorter) (the
          network of avm_nets.Localiser, heat map 8^3), run twice (the second time re-centred).
Training CTs are the cohort's CTs (train split) embedded in random synthetic chests
(avm_chest.py) with random fields of view from 80 mm to a whole chest (350 x 350 x 250 mm) and any
valve position in them, with random intensity scale/offset, per-tissue shifts (the case's labels)
and noise. The fine window's centre is drawn within +-FINE_JITTER_MM of the valve.
Writes avm_localiser_window.onnx (fine), avm_localiser_coarse.onnx, avm_localiser_weights.pt,
avm_localiser_card.md and puts the "localiser" block into every sidecar named by --sidecars (by default
the any-field-of-view model's, avm_unetdisp_anyfov.json: the default models keep their own localiser,
avm_localiser.onnx, which does better on the ~100 mm CTs it was trained on and on the unseen family).
"""
import argparse, json, os, sys, time
import numpy as np
import torch
import torch.nn as nn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import avm_net_common as C
import avm_nets as N
import avm_chest
import onnx_export

WINDOW_MM = (100.0, 100.0, 90.0)
COARSE_MM, STRIDE = 8.0, 2
FINE_JITTER_MM = 12.0
FOV_RANGE_MM = (80.0, 350.0)  # the smallest and largest edge random_fov draws


class CoarseLocaliser(nn.Module):
    """Coarse grid -> heat map at stride 2; plain convolutions without normalisation layers, so a
    grid of any size gets the same per-voxel computation (receptive field 21 cells, 168 mm at 8 mm)."""

    def __init__(self, base=8):
        super().__init__()

        def blk(cin, cout, stride=1):
            return nn.Sequential(nn.Conv3d(cin, cout, 3, stride=stride, padding=1), nn.LeakyReLU(0.01, inplace=True))
        b = base
        self.net = nn.Sequential(blk(1, b), blk(b, 2 * b, 2), blk(2 * b, 2 * b), blk(2 * b, 4 * b),
                                 blk(4 * b, 4 * b), blk(4 * b, 4 * b), nn.Conv3d(4 * b, 1, 1))

    def forward(self, x):
        return self.net(x)


def read_case(cohort, case):
    import nibabel as nib
    vol, m = C.read_ct_lps(os.path.join(cohort, case, "ct.nii.gz"))
    lab = np.asarray(nib.load(os.path.join(cohort, case, "labels.nii.gz")).dataobj).astype(np.uint8)
    truth = json.load(open(os.path.join(cohort, case, "truth.json")))
    rot = np.array(truth["pose"]["rotation"])
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    for s in ("wall", "leaflet0", "leaflet1", "leaflet2"):
        r = vtk.vtkXMLPolyDataReader(); r.SetFileName(os.path.join(cohort, case, s + ".vtp")); r.Update()
        p = vtk_to_numpy(r.GetOutput().GetPoints().GetData())
        lo, hi = np.minimum(lo, p.min(0)), np.maximum(hi, p.max(0))
    blood = float(np.median(vol[lab == 5])) if np.any(lab == 5) else 300.0
    d = dict(case=case, vol=vol, m=m, lab=lab, centre=0.5 * (lo + hi), axis=rot[:, 2], blood=blood)
    # 2 mm cell sums/counts over the case's own cell box (coarse cells are unions of them)
    blo, bhi = C.cell_box(m, vol.shape)
    ijk = np.stack(np.meshgrid(*[np.arange(s) for s in vol.shape], indexing="ij"), -1).reshape(-1, 3)
    lps = ijk @ m[:3, :3].T + m[:3, 3]
    q = np.floor((lps - blo) / 2.0).astype(np.int64)
    n2 = np.ceil((bhi - blo) / 2.0).astype(np.int64) + 1
    flat = (q[:, 2] * n2[1] + q[:, 1]) * n2[0] + q[:, 0]
    d["c2_lo"], d["c2_n"] = blo, n2
    d["c2_sum"] = np.bincount(flat, weights=vol.reshape(-1), minlength=int(np.prod(n2)))
    d["c2_cnt"] = np.bincount(flat, minlength=int(np.prod(n2))).astype(np.float64)
    return d


def random_fov(rng, centre):
    """An LPS box (lo, hi) of a random field of view holding the valve centre."""
    kind = rng.uniform()
    lo, hi = FOV_RANGE_MM
    if kind < 0.25:
        size = rng.uniform(lo, 130, 3)
    elif kind < 0.5:
        size = np.array([rng.uniform(130, 250), rng.uniform(130, 250), rng.uniform(100, 200)])
    else:
        size = np.array([rng.uniform(250, hi), rng.uniform(250, hi), rng.uniform(150, 250)])
    margin = np.minimum(25.0, size / 2 - 5)
    off = rng.uniform(-(size / 2 - margin), size / 2 - margin)
    c = np.asarray(centre) - off
    return c - size / 2, c + size / 2


def tissue_shift(rng, d):
    """Per-label HU shifts (blood, myocardium, wall, background) and a global scale/offset."""
    return dict(scale=1 + rng.uniform(-0.15, 0.15), offset=rng.uniform(-60, 60),
                blood=rng.uniform(200, 600) - d["blood"], myo=rng.uniform(-40, 60), bg=rng.uniform(-60, 60),
                noise=rng.uniform(0, 40))


def coarse_sample(d, rng):
    """(grid [n2][n1][n0] normalised, as avm_localise.c builds it for a CT of that field of view,
    the centre in heat-voxel coordinates (a, b, c), the heat map's size (a, b, c))."""
    flo, fhi = random_fov(rng, d["centre"])
    need = np.ceil((fhi - flo) / COARSE_MM).astype(int)
    need = (need + STRIDE - 1) // STRIDE * STRIDE
    fc = 0.5 * (flo + fhi)
    origin = fc - COARSE_MM * 0.5 * (need - 1)
    # align the coarse cells with the case's 2 mm cells (shift the field of view by < 2 mm)
    shift = np.mod(origin - COARSE_MM / 2 - d["c2_lo"], 2.0)
    origin, flo, fhi = origin - shift, flo - shift, fhi - shift
    cc = [origin[a] + COARSE_MM * np.arange(need[a]) for a in range(3)]
    Cc, B, A = np.meshgrid(cc[2], cc[1], cc[0], indexing="ij")
    pts = np.stack([A, B, Cc], -1)
    scene = avm_chest.ChestScene.random(rng, d["centre"], d["axis"], d["blood"])
    ts = tissue_shift(rng, d)
    scene.blood_hu += ts["blood"]
    chest = scene.hu(pts)
    # case means per coarse cell from the 2 mm cells (those inside the field of view)
    q0 = np.round((origin - COARSE_MM / 2 - d["c2_lo"]) / 2.0).astype(int)
    n2 = d["c2_n"]
    s2 = d["c2_sum"].reshape(n2[2], n2[1], n2[0])
    k2 = d["c2_cnt"].reshape(n2[2], n2[1], n2[0])
    c2 = [d["c2_lo"][a] + 2.0 * np.arange(n2[a]) + 1.0 for a in range(3)]
    inside = [(c2[a] > flo[a]) & (c2[a] < fhi[a]) for a in range(3)]
    s2 = s2 * inside[2][:, None, None] * inside[1][None, :, None] * inside[0][None, None, :]
    k2 = k2 * inside[2][:, None, None] * inside[1][None, :, None] * inside[0][None, None, :]
    S = np.zeros(tuple(need[::-1])); K = np.zeros(tuple(need[::-1]))
    f = int(round(COARSE_MM / 2.0))  # 2 mm cells per coarse cell along an axis
    for dz in range(f):
        for dy in range(f):
            for dx in range(f):
                iz = q0[2] + f * np.arange(need[2]) + dz
                iy = q0[1] + f * np.arange(need[1]) + dy
                ix = q0[0] + f * np.arange(need[0]) + dx
                okz, oky, okx = (iz >= 0) & (iz < n2[2]), (iy >= 0) & (iy < n2[1]), (ix >= 0) & (ix < n2[0])
                sub_s = s2[np.clip(iz, 0, n2[2] - 1)][:, np.clip(iy, 0, n2[1] - 1)][:, :, np.clip(ix, 0, n2[0] - 1)]
                sub_k = k2[np.clip(iz, 0, n2[2] - 1)][:, np.clip(iy, 0, n2[1] - 1)][:, :, np.clip(ix, 0, n2[0] - 1)]
                mask = okz[:, None, None] & oky[None, :, None] & okx[None, None, :]
                S += sub_s * mask; K += sub_k * mask
    case_mean = np.where(K > 0, S / np.maximum(K, 1), 0.0)
    blo, bhi = C.cell_box(d["m"], d["vol"].shape)
    w = avm_chest.embed_weight(pts, blo, bhi) * (K > 0)
    # the case's own blood shifts with the chest's (per cell by its HU band: labels are not cell means)
    hu = w * (case_mean + ts["blood"] * np.clip((case_mean - 150) / 150, 0, 1)) + (1 - w) * chest
    hu = hu * ts["scale"] + ts["offset"] + rng.normal(0, ts["noise"] / 8, hu.shape)
    in_fov = np.all((pts > flo - COARSE_MM / 2) & (pts < fhi + COARSE_MM / 2), -1)
    hu = np.where(in_fov, hu, C.HU_OUTSIDE)
    x = C.normalise(hu).astype(np.float32)
    # heat voxel t stands for origin + COARSE (STRIDE t + (STRIDE - 1) / 2)
    t = ((d["centre"] - origin) / COARSE_MM - 0.5 * (STRIDE - 1)) / STRIDE
    return x, t, need // STRIDE


def fine_sample(d, rng, jitter=FINE_JITTER_MM):
    """(32^3 normalised window input, valve in heat-voxel coordinates)."""
    flo, fhi = random_fov(rng, d["centre"])
    c = d["centre"] + rng.uniform(-jitter, jitter, 3)
    # placed as avm_localise.c places it: inside the field of view (shrunk to it where shorter)
    w = np.minimum(np.array(WINDOW_MM), fhi - flo)
    c = np.minimum(np.maximum(c, flo + 0.5 * w), fhi - 0.5 * w)
    step = w / C.LOC
    origin = c - step * 0.5 * (C.LOC - 1)
    ax = [origin[a] + step[a] * np.arange(C.LOC) for a in range(3)]
    Cc, B, A = np.meshgrid(ax[2], ax[1], ax[0], indexing="ij")
    pts = np.stack([A, B, Cc], -1)
    m = d["m"]
    ijk = np.einsum("ab,...b->...a", np.linalg.inv(m[:3, :3]), pts - m[:3, 3])
    case = C.trilinear(d["vol"], ijk, 0.0)
    li = np.clip(np.round(ijk).astype(int), 0, np.array(d["vol"].shape) - 1)
    lab = d["lab"][li[..., 0], li[..., 1], li[..., 2]]
    ts = tissue_shift(rng, d)
    case = case + ts["blood"] * (lab == 5) + ts["myo"] * (lab == 7) + ts["bg"] * (lab == 0)
    scene = avm_chest.ChestScene.random(rng, d["centre"], d["axis"], d["blood"] + ts["blood"])
    blo, bhi = C.cell_box(m, d["vol"].shape)
    inside_ct = np.all((ijk >= 0) & (ijk <= np.array(d["vol"].shape) - 1), -1)
    w = avm_chest.embed_weight(pts, blo, bhi) * inside_ct
    hu = w * case + (1 - w) * scene.hu(pts)
    hu = hu * ts["scale"] + ts["offset"] + rng.normal(0, ts["noise"], hu.shape)
    hu = np.where(np.all((pts > flo) & (pts < fhi), -1), hu, C.HU_OUTSIDE)
    r = C.LOC // C.HEAT
    t = ((d["centre"] - origin) / step - 0.5 * (r - 1)) / r
    return C.normalise(hu).astype(np.float32), t, (step * r).astype(np.float32)


def soft_argmax_t(heat, nh):
    """heat [B,1,c,b,a] logits -> (B, 3) expected (a, b, c) heat-voxel coordinate over the first nh cells."""
    B = heat.shape[0]
    out = []
    for i in range(B):
        h = heat[i, 0, :nh[i][2], :nh[i][1], :nh[i][0]]
        p = torch.softmax(h.reshape(-1), 0).reshape(h.shape)
        gc, gb, ga = [torch.arange(s, dtype=torch.float32) for s in h.shape]
        out.append(torch.stack([(p.sum((0, 1)) * ga).sum(), (p.sum((0, 2)) * gb).sum(), (p.sum((1, 2)) * gc).sum()]))
    return torch.stack(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cohort", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--sidecars", default="avm_unetdisp_anyfov.json",
                    help="comma-separated sidecars in --out that get the new localiser block")
    ap.add_argument("--init-fine", default="", help="start the fine localiser from this avm_unetdisp_weights.pt")
    ap.add_argument("--init-from", default="", help="fine-tune: start both localisers from this "
                    "avm_localiser_weights.pt (e.g. on a cohort with another valve family)")
    ap.add_argument("--coarse-steps", type=int, default=1500)
    ap.add_argument("--fine-steps", type=int, default=1500)
    ap.add_argument("--batch", type=int, default=4)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--limit", type=int, default=0, help="at most this many cases per split")
    ap.add_argument("--coarse-minutes", type=float, default=0, help="stop the coarse training after this (0: off)")
    ap.add_argument("--fine-minutes", type=float, default=0, help="stop the fine training after this (0: off)")
    ap.add_argument("--deadline", default="", help="HH:MM UTC: both trainings end by then (the coarse one leaves "
                    "the fine one 40%% of the time left when it starts), then export")
    a = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(a.seed)
    rng = np.random.default_rng([a.seed, 18])
    info = json.load(open(os.path.join(a.cohort, "cohort.json")))
    split = C.cohort_split(info)
    t0 = time.time()

    def log(msg):
        print(time.strftime("%H:%M:%S ") + msg, flush=True)
    cases = {s: [c for c in sorted(split) if split[c] == s] for s in ("train", "val")}
    if a.limit:
        cases = {k: v[:a.limit] for k, v in cases.items()}
    data = {s: [read_case(a.cohort, c) for c in v] for s, v in cases.items()}
    log("cases train %d val %d read (%.0f s)" % (len(data["train"]), len(data["val"]), time.time() - t0))
    vrng = np.random.default_rng([a.seed, 99])
    val_coarse = [coarse_sample(d, vrng) for d in data["val"]]
    val_fine = [fine_sample(d, vrng) for d in data["val"] for _ in range(2)]
    hist = dict(coarse=[], fine=[])

    # coarse
    net = CoarseLocaliser()
    init = torch.load(a.init_from) if a.init_from else None
    if init is not None:
        net.load_state_dict(init["coarse"])
        log("both localisers initialised from %s" % a.init_from)
    opt = torch.optim.Adam(net.parameters(), lr=2e-3)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=2e-3, total_steps=max(1, a.coarse_steps), pct_start=0.1)

    def coarse_val():
        net.eval(); err = []
        with torch.no_grad():
            for x, t, nh in val_coarse:
                p = soft_argmax_t(net(torch.from_numpy(x)[None, None]), [nh])[0].numpy()
                err.append(np.linalg.norm((p - t) * COARSE_MM * STRIDE))
        net.train()
        return float(np.mean(err)), float(np.percentile(err, 95)), float(np.max(err))
    tc = time.time()
    end = None
    if a.deadline:
        hh, mm = map(int, a.deadline.split(":"))
        g = time.gmtime()
        end = time.mktime((g.tm_year, g.tm_mon, g.tm_mday, hh, mm, 0, 0, 0, 0)) - time.timezone
        coarse_end = tc + 0.6 * max(0.0, end - tc)
    for step in range(a.coarse_steps):
        # one forward per draw (each has its own field of view, hence grid size), gradients summed
        opt.zero_grad()
        for _ in range(a.batch):
            x, t, nh = coarse_sample(data["train"][int(rng.integers(len(data["train"])))], rng)
            heat = net(torch.from_numpy(x)[None, None])
            p = soft_argmax_t(heat, [nh])[0]
            # cross-entropy towards the valve's heat voxel (a fast start) + the centre error in mm
            ti = np.clip(np.round(t).astype(int), 0, nh - 1)
            ce = nn.functional.cross_entropy(heat.reshape(1, -1), torch.tensor([(ti[2] * nh[1] + ti[1]) * nh[0] + ti[0]]))
            mm2 = (((p - torch.from_numpy(t).float()) * COARSE_MM * STRIDE) ** 2).sum()
            loss = (ce + 0.01 * mm2) / a.batch
            loss.backward()
        opt.step(); sched.step()
        late = (a.coarse_minutes and time.time() - tc > 60 * a.coarse_minutes) or (end and time.time() > coarse_end)
        if (step + 1) % 100 == 0 or step + 1 == a.coarse_steps or late:
            v = coarse_val()
            hist["coarse"].append(dict(step=step + 1, loss=float(loss), val_mean_mm=v[0], val_p95_mm=v[1],
                                       val_max_mm=v[2], seconds=time.time() - tc))
            log("coarse step %d loss %.3f val centre error mean %.2f p95 %.2f max %.2f mm (%.0f s)"
                % (step + 1, float(loss), v[0], v[1], v[2], time.time() - tc))
        if late:
            log("coarse training stopped by its time budget after step %d" % (step + 1))
            hist["coarse_stopped_at"] = step + 1
            break
    coarse = net.eval()

    # fine
    fine = N.Localiser(base=8)
    if init is not None:
        fine.load_state_dict(init["fine"])
    elif a.init_fine:
        fine.load_state_dict(torch.load(a.init_fine)["localiser"])
        log("fine localiser initialised from %s" % a.init_fine)
    opt = torch.optim.Adam(fine.parameters(), lr=1e-3)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=1e-3, total_steps=max(1, a.fine_steps), pct_start=0.1)
    ht = torch.from_numpy(np.stack(np.meshgrid(*[np.arange(C.HEAT)] * 3, indexing="ij"), -1)[..., ::-1].reshape(-1, 3)
                          .copy()).float()  # (a, b, c) of each heat voxel in [c][b][a] order

    def fine_val():
        fine.eval(); err = []
        with torch.no_grad():
            for x, t, smm in val_fine:
                p = N.soft_argmax(fine(torch.from_numpy(x)[None, None]), ht)[0].numpy()
                err.append(np.linalg.norm((p - t) * smm))
        fine.train()
        return float(np.mean(err)), float(np.percentile(err, 95)), float(np.max(err))
    tf = time.time()
    bs = 8
    for step in range(a.fine_steps):
        batch = [fine_sample(data["train"][int(rng.integers(len(data["train"])))], rng) for _ in range(bs)]
        x = torch.from_numpy(np.stack([b[0] for b in batch]))[:, None]
        t = torch.from_numpy(np.stack([b[1] for b in batch])).float()
        smm = torch.from_numpy(np.stack([b[2] for b in batch]))
        p = N.soft_argmax(fine(x), ht)
        loss = (((p - t) * smm) ** 2).sum(1).mean()
        opt.zero_grad(); loss.backward(); opt.step(); sched.step()
        late = (a.fine_minutes and time.time() - tf > 60 * a.fine_minutes) or (end and time.time() > end)
        if (step + 1) % 100 == 0 or step + 1 == a.fine_steps or late:
            v = fine_val()
            hist["fine"].append(dict(step=step + 1, loss=float(loss), val_mean_mm=v[0], val_p95_mm=v[1],
                                     val_max_mm=v[2], seconds=time.time() - tf))
            log("fine step %d loss %.2f mm^2 val centre error mean %.2f p95 %.2f max %.2f mm (%.0f s)"
                % (step + 1, float(loss), v[0], v[1], v[2], time.time() - tf))
        if late:
            log("fine training stopped by its time budget after step %d" % (step + 1))
            hist["fine_stopped_at"] = step + 1
            break
    fine.eval()

    # export (the coarse network with dynamic spatial axes: OpenCV runs it at any multiple of 4)
    onnx_export.export(fine, (1, 1, C.LOC, C.LOC, C.LOC), os.path.join(a.out, "avm_localiser_window.onnx"), "ct_small",
                       "heat")
    export_dynamic(coarse, os.path.join(a.out, "avm_localiser_coarse.onnx"))
    torch.save(dict(coarse=coarse.state_dict(), fine=fine.state_dict()), os.path.join(a.out, "avm_localiser_weights.pt"))
    block = dict(network="avm_localiser_window.onnx", input="ct_small", output="heat", size=C.LOC, heat_size=C.HEAT,
                 window_mm=list(WINDOW_MM), passes=2,
                 coarse=dict(network="avm_localiser_coarse.onnx", spacing_mm=COARSE_MM, stride=STRIDE))
    for s in a.sidecars.split(","):
        p = os.path.join(a.out, s)
        if os.path.exists(p):
            j = json.load(open(p))
            set_localiser(j, block)
            with open(p + ".tmp", "w") as f:
                json.dump(j, f, indent=2)
            os.replace(p + ".tmp", p)
    with open(os.path.join(a.out, "avm_localiser_history.json"), "w") as f:
        json.dump(hist, f, indent=1)
    write_card(a, data, hist, (time.time() - t0) / 60)
    log("done in %.1f min" % ((time.time() - t0) / 60))


def set_localiser(sidecar, block):
    """Put the localiser block into a sidecar dict. The CT's field of view is the localisers' input, so the
    training data's field-of-view range (avm infer's out-of-distribution warning) becomes the union of the
    shape network's training CTs and the localisers' random fields of view (per index axis: a stored CT's
    index axis may be any LPS axis, so every axis gets FOV_RANGE_MM)."""
    sidecar["localiser"] = block
    td = sidecar.get("training_data")
    if td and "field_of_view_mm" in td:
        f = td["field_of_view_mm"]
        td["field_of_view_mm"] = dict(min=[min(v, FOV_RANGE_MM[0]) for v in f["min"]],
                                      max=[max(v, FOV_RANGE_MM[1]) for v in f["max"]],
                                      source="union of the shape network's training CTs and the localisers' "
                                             "training fields of view (train_localisers.py)")


def export_dynamic(net, path):
    import onnx
    tmp = path + ".raw.onnx"
    with torch.no_grad():
        torch.onnx.export(net, torch.zeros(1, 1, 32, 32, 32), tmp, opset_version=11, input_names=["ct_coarse"],
                          output_names=["heat"], do_constant_folding=True,
                          dynamic_axes={"ct_coarse": {2: "d", 3: "h", 4: "w"}, "heat": {2: "hd", 3: "hh", 4: "hw"}})
    m = onnx_export.fold_identity(onnx.load(tmp))
    onnx.checker.check_model(m)
    onnx.save(m, path + ".tmp")
    os.replace(path + ".tmp", path)
    os.remove(tmp)


def write_card(a, data, hist, minutes):
    L = ["# Model card: avm_localiser_window (fine) + avm_localiser_coarse (model avm_unetdisp_anyfov)\n",
         "Written by Resources/Training/train_localisers.py; do not edit by hand.\n", "## Data\n",
         "The train split of `%s` (%d cases; validation %d cases, 1 coarse and 2 fine draws each), each case's CT embedded in a random "
         "synthetic chest (Resources/Training/avm_chest.py: body, fat, lungs, spine and ribs, heart chambers, "
         "ascending and descending aorta; the case's CT blended in over its box) with a random field of view "
         "(a quarter 80-130 mm, a quarter 130-250 mm, half 250-350 x 250-350 x 150-250 mm) holding the valve "
         "anywhere at least 25 mm inside it. Intensity randomisation per draw: blood 200-600 HU (the case's "
         "blood label and the chest's chambers and aorta), myocardium -40..+60 HU and background -60..+60 HU "
         "shifts (fine), scale 1 +- 0.15, offset +- 60 HU, noise SD 0-40 HU (coarse: / 8, cell means). "
         "Target: the valve centre (bounding-box centre of the case's true surfaces).\n"
         % (a.cohort, len(data["train"]), len(data["val"])),
         "## Networks\n",
         "- coarse: the CT's LPS cell box on a %g mm grid of cell means, padded to a multiple of %d, fully "
         "convolutional (6 conv layers, one of stride 2, no normalisation layer; receptive field 168 mm), heat map at stride %d, soft-argmax over the whole CT; loss cross-entropy to the valve's "
         "heat voxel + 0.01 x squared centre error (mm^2); %d steps of %d draws (each its own grid size)%s%s.\n"
         % (COARSE_MM, STRIDE, STRIDE, a.coarse_steps, a.batch,
            (", initialised from `%s`" % a.init_from) if a.init_from else "",
            " — STOPPED by its time budget after step %d" % hist["coarse_stopped_at"] if "coarse_stopped_at" in hist else ""),
         "- fine: avm_nets.Localiser (32^3 trilinear samples over a %s mm LPS window, heat 8^3), window centre "
         "drawn within +-%g mm of the valve, squared centre error loss, %d steps of batch 8%s; `avm infer` runs "
         "it twice (passes 2), the second window centred on the first answer%s.\n"
         % (" x ".join("%g" % w for w in WINDOW_MM), FINE_JITTER_MM, a.fine_steps,
            (", initialised from `%s`" % (a.init_from or a.init_fine)) if (a.init_from or a.init_fine) else "",
            " — STOPPED by its time budget after step %d" % hist["fine_stopped_at"] if "fine_stopped_at" in hist else ""),
         "Wall time %.1f min (1 torch thread, nice %d, shared machine).\n" % (minutes, getattr(a, "nice", os.nice(0))),
         "## Validation (synthetic chests around the validation cases)\n",
         "| network | step | val centre error mean (mm) | p95 | max |", "|---|---|---|---|---|"]
    for k in ("coarse", "fine"):
        for h in hist[k][:: max(1, len(hist[k]) // 8)] + hist[k][-1:]:
            L.append("| %s | %d | %.2f | %.2f | %.2f |" % (k, h["step"], h["val_mean_mm"], h["val_p95_mm"], h["val_max_mm"]))
    L.append("\nThe whole pipeline on test CTs (orientations, fields of view, the unseen family) is in "
             "Testing/Benchmarks/results/generalisation.md.\n")
    with open(os.path.join(a.out, "avm_localiser_card.md"), "w") as f:
        f.write("\n".join(L) + "\n")


if __name__ == "__main__":
    main()
