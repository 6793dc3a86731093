#!/usr/bin/python3
"""Train the localiser and UNet-Disp from scratch (seeded), export ONNX, write the model card.

  /usr/bin/python3 Resources/Training/train_unetdisp.py --work WORK --out Resources/Models \
      [--loc-epochs 40] [--epochs 12] [--seed 1]

Reads WORK/npy/*.npz (prepare_data.py) and the template (WORK/gt/<first case>.vtk gives the quads:
every fitted mesh shares the template's nodes and quads). Writes to --out:
  avm_unetdisp_weights.pt                 the PyTorch weights (benchmarks compare against them)
  avm_localiser.onnx, avm_unetdisp.onnx   networks (opset 11, Identity folded, OpenCV-4.6-safe ops)
  avm_unetdisp.json                       sidecar metadata read by avm_infer (crop, normalisation,
                                          node count, the localiser)
  avm_unetdisp_nodes.bin                  the initial template nodes (training mean shape, crop-
                                          normalised, float32 little-endian, N x 3)
  avm_unetdisp_card.md, avm_unetdisp_history.json  model card and loss curves
Checkpoints go to WORK/ckpt or --ckpt (resumable with --resume).

Augmentation (default; --no-aug trains on the K precomputed crops of prepare_data.py instead): every
step draws, per training sample, a fresh crop from the whole CT (held in memory, HU) with
torch affine_grid/grid_sample (trilinear at the crop's voxel centres, as the C crop): centre jitter
uniform in +-AUG_JITTER_MM per LPS axis, a rotation about the jittered centre by an angle uniform in
[0, AUG_ROT_DEG] about a uniformly random axis (the crop grid is rotated and the ground-truth nodes
get the inverse rotation, so they stay consistent), and an intensity jitter hu' = s * hu + o
(s uniform 1 +- AUG_INT_SCALE, o uniform +-AUG_INT_OFFSET HU) before the normalisation. The draws
come from a numpy Generator seeded with --seed (its state is checkpointed), so a run is reproducible.
Validation and test metrics stay on the unaugmented true-centre crops. Single-threaded on purpose: on this shared
2-core machine one torch thread ran a step 2-4x faster than two (OpenMP spin contention).
"""
import argparse, glob, json, os, sys, time
import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import avm_data_stats
import avm_net_common as C
import avm_train_common
import avm_nets as N
import onnx_export


def load(work):
    data = {"train": [], "val": [], "test": []}
    for f in sorted(glob.glob(os.path.join(work, "npy", "case_*.npz"))):
        z = np.load(f)
        data[str(z["split"])].append(dict(case=os.path.basename(f)[:-4], loc=z["loc"], loc_c=z["loc_c"],
                                          centre=z["centre"], crops=z["crops"], nodes=z["nodes"],
                                          m=z["m"], shape=z["shape"]))
    return data


def train_localiser(data, a, coords, log):
    torch.manual_seed(a.seed)
    net = N.Localiser(base=a.loc_base)
    opt = torch.optim.Adam(net.parameters(), lr=2e-3)
    x = torch.from_numpy(np.stack([d["loc"] for d in data["train"]]))[:, None]
    y = torch.from_numpy(np.stack([d["loc_c"] for d in data["train"]]))
    g = torch.Generator().manual_seed(a.seed)
    hist = []
    for ep in range(a.loc_epochs):
        perm = torch.randperm(len(x), generator=g)
        net.train(); tot = 0.0
        for i in range(0, len(x), a.loc_batch):
            idx = perm[i:i + a.loc_batch]
            p = N.soft_argmax(net(x[idx]), coords)
            loss = ((p - y[idx]) ** 2).sum(1).mean()
            opt.zero_grad(); loss.backward(); opt.step(); tot += loss.item() * len(idx)
        err = centre_errors(net, data["val"], coords)
        hist.append(dict(epoch=ep + 1, train_loss=tot / len(x), val_centre_err_mm=float(np.mean(err))))
        log("loc epoch %d loss %.5f val centre error %.2f mm" % (ep + 1, tot / len(x), np.mean(err)))
    return net, hist


def trained_localiser(data, a, coords, log, lpath):
    """The seeded localiser: reused from its checkpoint lpath on --resume (deterministic, so
    reusing equals retraining), else trained and checkpointed. Returns (net, history)."""
    if a.resume and os.path.exists(lpath):
        s = torch.load(lpath)
        loc = N.Localiser(base=a.loc_base); loc.load_state_dict(s["net"])
        log("localiser reused from %s" % lpath)
        return loc, s["hist"]
    loc, hist = train_localiser(data, a, coords, log)
    torch.save(dict(net=loc.state_dict(), hist=hist), lpath + ".tmp"); os.replace(lpath + ".tmp", lpath)
    return loc, hist


def load_ct_tensors(work, cases, log):
    """Whole CT of each case as a torch [1,1,K,J,I] tensor of HU - HU_OUTSIDE (so grid_sample's zero
    padding is HU_OUTSIDE) and the LPS -> normalised-grid affine (align_corners=True)."""
    t0 = time.time()
    for d in cases:
        vol, m = C.read_ct_lps(os.path.join(work, "cohort", d["case"], "ct.nii.gz"))
        assert np.allclose(m, d["m"]) and tuple(vol.shape) == tuple(d["shape"]), d["case"]
        d["ct"] = torch.from_numpy(np.ascontiguousarray((vol - C.HU_OUTSIDE).transpose(2, 1, 0)))[None, None]
        dims = np.array(vol.shape, dtype=np.float64)
        # grid coordinate g = 2 ijk / (dims - 1) - 1, ijk = Minv (x - t)
        d2 = np.diag(2.0 / (dims - 1.0))
        minv = np.linalg.inv(m[:3, :3])
        d["g_lin"] = d2 @ minv
        d["g_off"] = -d2 @ minv @ m[:3, 3] - 1.0
    log("whole CTs of %d training cases in memory (%.0f s, %.0f MB)"
        % (len(cases), time.time() - t0, sum(d["ct"].numel() * 4 for d in cases) / 1e6))


def random_rotation(rng, max_deg):
    axis = rng.normal(size=3); axis /= np.linalg.norm(axis)
    ang = np.deg2rad(rng.uniform(0.0, max_deg))
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(ang) * k + (1 - np.cos(ang)) * (k @ k)


def augmented_sample(d, rng, a, identity=False):
    """One augmented (crop [CROP^3], nodes [N,3]) pair of case d (see the module docstring).
    Crop voxel u (crop-normalised, (L, P, S) order) sits at LPS x = c + HALF * R u, c = centre + t;
    a node at x has u = R^T (x - c) / HALF."""
    if identity:
        t, R, s, o = np.zeros(3), np.eye(3), 1.0, 0.0
    else:
        t = rng.uniform(-a.aug_jitter_mm, a.aug_jitter_mm, size=3)
        R = random_rotation(rng, a.aug_rot_deg)
        s = 1.0 + rng.uniform(-a.aug_int_scale, a.aug_int_scale)
        o = rng.uniform(-a.aug_int_offset, a.aug_int_offset)
    if "R0" in d:  # --frame: the crop in the valve's frame (avm_frame.py), the draw's rotation within it
        R = d["R0"] @ R
    c = d["centre"] + t
    theta = np.concatenate([d["g_lin"] @ R * C.HALF, (d["g_lin"] @ c + d["g_off"])[:, None]], 1)
    grid = torch.nn.functional.affine_grid(torch.from_numpy(theta).float()[None], (1, 1, C.CROP, C.CROP, C.CROP),
                                           align_corners=True)
    hu = torch.nn.functional.grid_sample(d["ct"], grid, mode="bilinear", padding_mode="zeros",
                                         align_corners=True)[0, 0] + C.HU_OUTSIDE
    x = torch.clamp((s * hu + o - C.HU_MIN) / (C.HU_MAX - C.HU_MIN), 0.0, 1.0) * 2.0 - 1.0
    n0 = d.get("nodes_lps0", d["nodes"][0]).astype(np.float64) * C.HALF  # nodes - centre, mm (LPS)
    u = ((n0 - t) @ R) / C.HALF                     # rows: R^T (x - c) / HALF
    return x, torch.from_numpy(u.astype(np.float32))


def to_frame(work, data, log):
    """--frame: each case's ground-truth valve frame R0 (avm_frame.valve_frame of its LPS nodes); the
    validation/test crops and nodes become the unjittered frame crops (crop voxel u at centre + HALF R0 u)
    and the training draws rotate within the frame. The LPS node offsets stay in nodes_lps0."""
    import avm_frame
    t0 = time.time()
    load_ct_tensors(work, data["val"] + data["test"], log)
    for split in ("train", "val", "test"):
        for d in data[split]:
            n0 = d["nodes"][0].astype(np.float64)
            d["R0"] = avm_frame.valve_frame(n0 * C.HALF + d["centre"])
            d["nodes_lps0"] = n0.astype(np.float32)
            x, u = augmented_sample(d, None, None, identity=True)
            d["crops"] = x.numpy()[None]
            d["nodes"] = u.numpy()[None]
            if split != "train":
                del d["ct"]
    log("frame crops: ground-truth frames of %d cases (%.0f s)" % (sum(len(v) for v in data.values()), time.time() - t0))


def centre_errors(net, cases, coords):
    """Centre error in mm (LPS distance between the soft-argmax centre and the true centre)."""
    net.eval(); out = []
    with torch.no_grad():
        for d in cases:
            p = N.soft_argmax(net(torch.from_numpy(d["loc"])[None, None]), coords)[0].numpy()
            out.append(float(np.linalg.norm(C.loc_norm_to_lps(p, d["m"], d["shape"]) - d["centre"])))
    return out


def node_metrics(net, cases, tmpl, edges, a):
    """Mean (over cases) of the mean node distance (mm) and the eq. 1 loss, crops at the true centre."""
    net.eval(); dist, losses = [], []
    with torch.no_grad():
        for d in cases:
            x = torch.from_numpy(d["crops"][:1])[:, None]
            u = tmpl[None] + N.sample_nodes(net(x), tmpl[None])
            t = torch.from_numpy(d["nodes"][:1])
            dist.append(float((u - t).norm(dim=-1).mean() * C.HALF))
            losses.append(float(N.loss_eq1(u * C.HALF, t * C.HALF, edges)[0]))
    return float(np.mean(dist)), float(np.mean(losses))


def augmentation_of(a):
    if a.no_aug:
        return dict(kind="precomputed crops (prepare_data.py jitter)")
    aug = dict(kind="on the fly", jitter_mm=a.aug_jitter_mm, rotation_deg=a.aug_rot_deg,
               intensity_scale=a.aug_int_scale, intensity_offset_hu=a.aug_int_offset, samples_per_case=a.samples_per_case)
    if getattr(a, "frame", False):
        aug["crop_frame"] = "valve (avm_frame.py); rotation_deg is the jitter within it"
    if getattr(a, "domain_rand", False):
        aug["domain_randomisation"] = dict(module="avm_domain.py", probability=a.domain_rand_prob,
                                           deform_mm=a.dr_deform_mm, wave_mm=list(a.dr_wave_mm), scale=a.dr_scale)
    return aug


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--manifest", default="", help="train on a lab's own cohort: a CSV of CTs and fitted meshes or case "
                    "folders (avm_manifest.py); WORK is filled from it")
    ap.add_argument("--avm", default="", help="the avm executable (--manifest rows that must be fitted first)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--epochs", type=int, default=12)
    ap.add_argument("--batch", type=int, default=2)
    ap.add_argument("--lr", type=float, default=2e-3)
    ap.add_argument("--base", type=int, default=8)
    ap.add_argument("--levels", type=int, default=3)
    ap.add_argument("--loc-epochs", type=int, default=40)
    ap.add_argument("--loc-batch", type=int, default=8)
    ap.add_argument("--loc-base", type=int, default=8)
    ap.add_argument("--max-minutes", type=float, default=0, help="stop UNet training after this (0: off); "
                    "a stopped run is recorded as such in the card")
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--ckpt", default="", help="checkpoint directory (default WORK/ckpt)")
    ap.add_argument("--no-aug", action="store_true", help="train on the precomputed crops (session-2 recipe)")
    ap.add_argument("--samples-per-case", type=int, default=4, help="augmented samples per training case and epoch")
    ap.add_argument("--aug-jitter-mm", type=float, default=4.0)
    ap.add_argument("--aug-rot-deg", type=float, default=12.0)
    ap.add_argument("--aug-int-scale", type=float, default=0.1)
    ap.add_argument("--aug-int-offset", type=float, default=50.0)
    ap.add_argument("--domain-rand", action="store_true", help="on-the-fly domain randomisation (avm_domain.py: "
                    "tissue HU, calcium and streaks, neighbours, blur, slice profile, noise, smooth deformation)")
    ap.add_argument("--domain-rand-prob", type=float, default=1.0, help="with --domain-rand: the share of draws "
                    "that are randomised (the others are the plain augmented crops)")
    ap.add_argument("--dr-deform-mm", type=float, default=1.5, help="with --domain-rand: largest amplitude of each of "
                    "the three sinusoidal scene deformations (mm)")
    ap.add_argument("--dr-wave-mm", type=lambda t: [float(v) for v in t.split(",")], default=[40.0, 90.0],
                    help="with --domain-rand: their wavelength range LO,HI (mm)")
    ap.add_argument("--dr-scale", type=float, default=0.0, help="with --domain-rand: anisotropic stretch of the scene "
                    "about the crop centre, factors in 1 +- this along random orthogonal axes (0: off)")
    ap.add_argument("--frame", action="store_true", help="crops in the valve's frame (avm_frame.py: the crown row's "
                    "axis and rotation from the ground truth; --aug-rot-deg is then the rotation jitter within that frame, "
                    "for the first pass's frame error at inference)")
    ap.add_argument("--first-pass", default="avm_unetdisp.onnx", help="with --frame: the model whose nodes give the "
                    "frame at inference (the sidecar's crop_frame.first_pass, a file beside the exported model)")
    ap.add_argument("--name", default="avm_unetdisp", help="stem of the exported files (NAME.onnx, NAME.json, ...)")
    ap.add_argument("--time-steps", type=int, default=0, help="development: time this many training steps and exit")
    ap.add_argument("--limit", type=int, default=0, help="development: use at most this many cases per split")
    ap.add_argument("--init-from", default="", help="fine-tune: start the UNet from this avm_unetdisp_weights.pt and take "
                    "its localiser unchanged (its avm_unetdisp_history.json beside it is quoted in the card)")
    ap.add_argument("--data-desc", default="Synthetic cohort `avm synth --count 172 --seed 1` (paper's split)",
                    help="the model card's one-line description of WORK's cohort(s)")
    ap.add_argument("--retrain-localiser", action="store_true", help="with --init-from: train the whole-CT localiser "
                    "afresh on this work's data (seeded, --loc-epochs) instead of keeping the file's")
    a = ap.parse_args()
    if a.frame and (a.no_aug or a.domain_rand):
        ap.error("--frame needs the plain on-the-fly augmentation (neither --no-aug nor --domain-rand)")
    if a.init_from and not os.path.isfile(a.init_from):
        ap.error("--init-from %s: no such file (an avm_unetdisp_weights.pt is expected)" % a.init_from)
    torch.set_num_threads(1)
    torch.manual_seed(a.seed); np.random.seed(a.seed)
    os.makedirs(a.out, exist_ok=True)
    ck = a.ckpt or os.path.join(a.work, "ckpt"); os.makedirs(ck, exist_ok=True)
    log = avm_train_common.open_log(os.path.join(ck, "train.log"))
    t0 = time.time()
    avm_train_common.prepare_manifest(a, "train_unetdisp.py", log)
    data = load(a.work)
    if a.limit:
        data = {k: v[:a.limit] for k, v in data.items()}
    log("cases train %d val %d test %d" % tuple(len(data[k]) for k in ("train", "val", "test")))
    gt0 = sorted(glob.glob(os.path.join(a.work, "gt", "case_*.vtk")))[0]
    quads = C.read_vtk_quads(gt0)
    edges = torch.from_numpy(C.neighbour_edges(quads))
    coords = torch.from_numpy(C.heat_coords()).float()

    lpath = os.path.join(ck, "localiser.pt")
    init = None
    if a.init_from:   # fine-tuning: the localiser does not depend on the node layout, so it is kept
        init = torch.load(a.init_from)
        hp = os.path.join(os.path.dirname(os.path.abspath(a.init_from)), "avm_unetdisp_history.json")
        prev = json.load(open(hp)) if os.path.exists(hp) else dict(localiser=[], unetdisp=[])
        a.init_history = prev["unetdisp"]
        if a.retrain_localiser:  # new data (e.g. another family) the kept localiser never saw
            loc, loc_hist = trained_localiser(data, a, coords, log, lpath)
        else:
            loc = N.Localiser(base=init["config"]["loc_base"]); loc.load_state_dict(init["localiser"])
            loc_hist = prev["localiser"]
        log("UNet initialised from %s (%d earlier UNet epochs), localiser %s" % (
            a.init_from, len(a.init_history), "trained afresh" if a.retrain_localiser else "kept"))
    else:
        loc, loc_hist = trained_localiser(data, a, coords, log, lpath)
    loc_val = centre_errors(loc, data["val"], coords)
    loc_test = centre_errors(loc, data["test"], coords)
    log("localiser: val centre error %.2f +- %.2f mm, test %.2f +- %.2f mm (%.0f s)"
        % (np.mean(loc_val), np.std(loc_val), np.mean(loc_test), np.std(loc_test), time.time() - t0))

    # initial template: the mean of the training ground truth in crop coordinates (true centre; with --frame
    # the frame crop's coordinates, to_frame)
    tmpl_np = np.mean([d["nodes"][0] for d in data["train"]], axis=0).astype(np.float32)
    tmpl = torch.from_numpy(tmpl_np)
    if a.no_aug:
        xs = np.concatenate([d["crops"] for d in data["train"]])
        ys = np.concatenate([d["nodes"] for d in data["train"]])
        n_samples = len(xs)
        log("UNet training samples %d (precomputed crops per case %d)" % (n_samples, n_samples // max(1, len(data["train"]))))
    else:
        load_ct_tensors(a.work, data["train"], log)
        n_samples = a.samples_per_case * len(data["train"])
        sampler = augmented_sample
        if a.domain_rand:
            import avm_domain
            avm_domain.attach_labels(data["train"], os.path.join(a.work, "cohort"))
            sampler = avm_domain.randomised_sample
            if a.domain_rand_prob < 1.0:
                def sampler(d, rng, a, identity=False):
                    if identity or rng.uniform() < a.domain_rand_prob:
                        return avm_domain.randomised_sample(d, rng, a, identity)
                    return augmented_sample(d, rng, a)
        # the augmented path at zero augmentation reproduces the precomputed true-centre crop
        d = data["train"][0]
        x0, u0 = sampler(d, None, a, identity=True)
        err_x = float((x0 - torch.from_numpy(d["crops"][0])).abs().max())
        err_u = float((u0 - torch.from_numpy(d["nodes"][0])).abs().max()) * C.HALF
        log("augmented-path check on %s: crop max |diff| %.2e, nodes max |diff| %.2e mm" % (d["case"], err_x, err_u))
        assert err_x < 1e-3 and err_u < 1e-4, "augmented crop does not match the precomputed crop"
        if a.frame:
            to_frame(a.work, data, log)
        log("UNet training samples per epoch %d (%d augmented draws per case: jitter +-%g mm, rotation <= %g deg, "
            "intensity scale 1+-%g offset +-%g HU)" % (n_samples, a.samples_per_case, a.aug_jitter_mm, a.aug_rot_deg,
                                                        a.aug_int_scale, a.aug_int_offset))
    aug_rng = np.random.default_rng([a.seed, 7])
    torch.manual_seed(a.seed)
    net = N.UNetDisp(size=C.CROP, base=a.base, levels=a.levels)
    if init is not None:
        net.load_state_dict(init["unet"])
    opt = torch.optim.Adam(net.parameters(), lr=a.lr)
    steps_per_epoch = (n_samples + a.batch - 1) // a.batch
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=a.lr, total_steps=a.epochs * steps_per_epoch,
                                                pct_start=0.1)
    g = torch.Generator().manual_seed(a.seed + 1)
    hist, start_ep, stopped = [], 0, False
    cpath = os.path.join(ck, "unetdisp.pt")
    if a.resume and os.path.exists(cpath):
        s = torch.load(cpath)
        net.load_state_dict(s["net"]); opt.load_state_dict(s["opt"]); sched.load_state_dict(s["sched"])
        g.set_state(s["gen"]); hist, start_ep = s["hist"], s["epoch"]
        if "aug_rng" in s:
            aug_rng.bit_generator.state = s["aug_rng"]
        log("resumed at epoch %d" % start_ep)
    t_unet = time.time()
    best = dict(dist=float("inf"), epoch=0, state=None)
    bpath = os.path.join(ck, "unetdisp_best.pt")
    if start_ep and os.path.exists(bpath):  # a resumed run keeps its best-validation epoch so far
        s = torch.load(bpath)
        best = dict(dist=s["dist"], epoch=s["epoch"], state=s["net"])
        log("best so far: epoch %d (%.3f mm)" % (best["epoch"], best["dist"]))
    for ep in range(start_ep, a.epochs):
        net.train(); perm = torch.randperm(n_samples, generator=g); te = time.time()
        tot = geo = mcs = 0.0
        for i in range(0, n_samples, a.batch):
            idx = perm[i:i + a.batch].numpy()
            if a.no_aug:
                x = torch.from_numpy(xs[idx])[:, None]
                t = torch.from_numpy(ys[idx])
            else:
                pairs = [sampler(data["train"][j % len(data["train"])], aug_rng, a) for j in idx]
                x = torch.stack([p[0] for p in pairs])[:, None]
                t = torch.stack([p[1] for p in pairs])
            u = tmpl[None] + N.sample_nodes(net(x), tmpl[None].expand(len(idx), -1, -1))
            loss, lg, lm = N.loss_eq1(u * C.HALF, t * C.HALF, edges)
            opt.zero_grad(); loss.backward(); opt.step(); sched.step()
            tot += loss.item() * len(idx); geo += lg.item() * len(idx); mcs += lm.item() * len(idx)
            if a.time_steps and i // a.batch + 1 == a.time_steps:
                log("timed %d steps: %.3f s/step (base %d)" % (a.time_steps, (time.time() - te) / a.time_steps, a.base))
                return
        vd, vl = node_metrics(net, data["val"], tmpl, edges, a)
        hist.append(dict(epoch=ep + 1, train_loss=tot / n_samples, train_geom=geo / n_samples, train_mc=mcs / n_samples,
                         val_loss=vl, val_mean_node_dist_mm=vd, seconds=time.time() - te))
        log("epoch %d/%d loss %.3f (geom %.3f mc %.3f) val loss %.3f val node dist %.3f mm  %.0f s/epoch"
            % (ep + 1, a.epochs, tot / n_samples, geo / n_samples, mcs / n_samples, vl, vd, time.time() - te))
        if vd < best["dist"]:  # model selection on the validation split (the val split's purpose)
            best = dict(dist=vd, epoch=ep + 1, state={k: v.detach().clone() for k, v in net.state_dict().items()})
        torch.save(dict(net=net.state_dict(), opt=opt.state_dict(), sched=sched.state_dict(), gen=g.get_state(),
                        aug_rng=aug_rng.bit_generator.state, hist=hist, epoch=ep + 1,
                        best_epoch=best["epoch"], best_dist=best["dist"]), cpath + ".tmp")
        if best["epoch"] == ep + 1:
            torch.save(dict(net=best["state"], epoch=ep + 1, dist=best["dist"]), bpath)
        os.replace(cpath + ".tmp", cpath)
        if a.max_minutes and (time.time() - t_unet) / 60 > a.max_minutes and ep + 1 < a.epochs:
            stopped = True
            log("stopped by --max-minutes after epoch %d" % (ep + 1))
            break
    train_minutes = (time.time() - t0) / 60
    if best["state"] is not None:
        net.load_state_dict(best["state"])
        log("exporting the weights of epoch %d (lowest val mean node distance %.3f mm)" % (best["epoch"], best["dist"]))
    a.best_epoch = best["epoch"]
    vd, vl = node_metrics(net, data["val"], tmpl, edges, a)
    td, tl = node_metrics(net, data["test"], tmpl, edges, a)
    d0 = float(np.mean([np.linalg.norm(tmpl_np - d["nodes"][0], axis=1).mean() * C.HALF for d in data["val"]]))

    # export
    if not a.frame:  # a frame model localises with its first pass
        onnx_export.export(loc, (1, 1, C.LOC, C.LOC, C.LOC), os.path.join(a.out, "avm_localiser.onnx"), "ct_small", "heat")
    onnx_export.export(net, (1, 1, C.CROP, C.CROP, C.CROP), os.path.join(a.out, a.name + ".onnx"), "ct_crop",
                       "displacement")
    tmpl_np.astype("<f4").tofile(os.path.join(a.out, a.name + "_nodes.bin"))
    torch.save(dict(unet=net.state_dict(), localiser=loc.state_dict(),
                    config=dict(base=a.base, levels=a.levels, loc_base=a.loc_base, crop=C.CROP)),
               os.path.join(a.out, a.name + "_weights.pt"))
    meta = dict(format="avm-unetdisp", format_version=1, network=a.name + ".onnx", input="ct_crop",
                output="displacement", crop_size=C.CROP, spacing_mm=C.SPACING,
                intensity=dict(hu_min=C.HU_MIN, hu_max=C.HU_MAX, hu_outside=C.HU_OUTSIDE,
                               formula="clamp((hu-hu_min)/(hu_max-hu_min),0,1)*2-1"),
                node_count=int(tmpl_np.shape[0]), quad_count=int(quads.shape[0]), nodes_file=a.name + "_nodes.bin",
                displacement_units="crop-normalised: mm = value * spacing_mm * (crop_size-1)/2",
                localiser=dict(network="avm_localiser.onnx", input="ct_small", output="heat", size=C.LOC,
                               heat_size=C.HEAT),
                training_data=avm_data_stats.training_data(a.work, data, augmentation_of(a)))
    if a.frame:
        del meta["localiser"]
        meta["crop_frame"] = dict(kind="valve", first_pass=a.first_pass,
                                  definition="avm_frame.py: crown-row plane normal (inflow to outflow), crown phase "
                                             "(column 0 towards x) of the first pass's nodes; crop voxel u at centre + HALF * "
                                             "R u, centre the first pass's own crop centre (localised or given)")
    with open(os.path.join(a.out, a.name + ".json"), "w") as f:
        json.dump(meta, f, indent=2)
    history = dict(localiser=loc_hist, unetdisp=hist)
    with open(os.path.join(a.out, a.name + "_history.json"), "w") as f:
        json.dump(history, f, indent=1)
    card = write_card(a, data, hist, loc_hist, loc_val, loc_test, vd, vl, td, tl, d0, train_minutes, stopped,
                      steps_per_epoch)
    card += "\n" + "\n".join(avm_data_stats.card_lines(meta["training_data"])) + "\n"
    with open(os.path.join(a.out, a.name + "_card.md"), "w") as f:
        f.write(card)
    log("done in %.1f min" % train_minutes)


def write_card(a, data, hist, loc_hist, loc_val, loc_test, vd, vl, td, tl, d0, minutes, stopped, spe):
    L = []
    L.append("# Model card: avm_unetdisp (UNet-Disp) + avm_localiser\n")
    L.append("Written by Resources/Training/train_unetdisp.py; do not edit by hand.\n")
    L.append("## Data\n")
    L.append("%s: train %d, val %d, test %d cases. "
             "Ground truth: `avm fit` quad meshes (template nodes, %s). Rebuild: "
             "`/usr/bin/python3 Resources/Training/prepare_data.py --avm build/bin/avm --work WORK`.\n"
             % (a.data_desc, len(data["train"]), len(data["val"]), len(data["test"]), "9837 nodes"))
    L.append("## Inputs and why\n")
    L.append("- Crop %d^3 at %.3f mm (%.1f mm field of view), %s. "
             "The fitted roots span at most about 38 mm (|u| <= 0.66 of the half-extent at the true centre), so the "
             "root fits with room for the localiser's error (test centre error %.2f mm, below). 48^3 at 1.25 mm was the "
             "first choice, but on this shared 2-core machine a base-8 batch-2 step took 18-41 s at 48^3 against "
             "2.2 s at 32^3 (session 1, load 9-10, one thread). Session 3: a batch-2 step with on-the-fly "
             "augmentation took 0.29 s at base 8, 0.46 s at base 12, 0.57 s at base 16 (load 3-5, one thread); "
             "the C network part of `avm infer` took 0.18-0.23 s at base 8 and 0.31-0.42 s at base 12 (load 4), "
             "so base 12 keeps CT to mesh under 1 s.\n"
             % (C.CROP, C.SPACING, C.SPACING * C.CROP, "rotated into the valve's frame around the first pass's centre "
                "(below)" if getattr(a, "frame", False) else "axis-aligned in LPS around the localised centre",
                np.mean(loc_test)))
    L.append("- The cohort's pose is anatomical (axis tilted 20-50 degrees towards patient right-anterior, cusps "
             "within +-20 degrees of their usual places) and its CT shows the left and right coronary arteries: "
             "with session 1's uniformly random twist the cusps could not be told apart and the same network "
             "stayed at 11.5 mm.\n")
    if getattr(a, "frame", False):
        L.append("- **Crop in the valve's frame** (--frame, Resources/Training/avm_frame.py): the crop grid is rotated "
                 "into each case's ground-truth frame (axis: the normal of the wall crown row's least-squares plane, "
                 "inflow to outflow; rotation: the crown's phase about it), so the network sees every valve in one "
                 "pose; the training draws rotate by up to %g degrees within that frame and move the centre by up to "
                 "+-%g mm, for the first pass's error. At inference the frame comes from the nodes of the first-pass "
                 "model `%s` (sidecar crop_frame), the centre is the first pass's own (localised or given).\n" % (a.aug_rot_deg, a.aug_jitter_mm, a.first_pass))
    L.append("- Intensity: clamp((HU - %g) / %g, 0, 1) * 2 - 1; outside the CT HU = %g.\n"
             % (C.HU_MIN, C.HU_MAX - C.HU_MIN, C.HU_OUTSIDE))
    L.append("- Localiser: whole CT resampled to %d^3 over its index box, heat map %d^3, soft-argmax.\n" % (C.LOC, C.HEAT))
    L.append("- Initial template: mean of the training ground truths in crop coordinates (avm_unetdisp_nodes.bin).\n")
    if a.no_aug:
        L.append("- Training crops: %d per training case (prepare_data.py), centre jittered uniformly by +-4 mm "
                 "(the first unjittered); no on-the-fly augmentation (--no-aug).\n"
                 % (sum(len(d["crops"]) for d in data["train"]) // max(1, len(data["train"]))))
    else:
        L.append("- Training crops: drawn on the fly every step from the whole CT (torch affine_grid/grid_sample, "
                 "trilinear at the crop's voxel centres like the C crop), %d draws per training case and epoch, "
                 "seeded (numpy Generator from --seed, checkpointed): centre jitter uniform +-%g mm per LPS axis "
                 "(the localiser's test error is about 1.3-2 mm), rotation of the crop grid about the jittered "
                 "centre by an angle uniform in [0, %g] degrees about a uniformly random axis (the ground-truth "
                 "nodes get the inverse rotation; the cohort's own pose spread is 20-50 degrees of tilt and +-20 "
                 "degrees of twist), intensity hu' = s hu + o with s uniform 1 +- %g and o uniform +- %g HU before "
                 "the normalisation. At zero augmentation the path reproduces prepare_data.py's true-centre crop "
                 "(checked at start-up, max difference < 1e-3). Validation and test metrics use the unaugmented "
                 "true-centre crops. Session 2's model (4 precomputed jittered crops per case, no rotation or "
                 "intensity jitter, base 8, 14 epochs) plateaued at val 1.31 mm while its training loss kept "
                 "falling (overfitting).\n"
                 % (a.samples_per_case, a.aug_jitter_mm, a.aug_rot_deg, a.aug_int_scale, a.aug_int_offset))
    if getattr(a, "domain_rand", False):
        L.append("- Domain randomisation (--domain-rand, Resources/Training/avm_domain.py, on top of the pose and "
                 "intensity draws above): per draw the crop is re-rendered from the case's CT and labels: blood "
                 "200-600 HU with a gradient up to 2 HU/mm, wall, leaflet, myocardium and background shifts, 0-3 "
                 "calcium deposits of 500-2000 HU with streaks and a beam-hardening halo, 0-2 neighbouring "
                 "ellipsoids of -100..600 HU, blur 0.3-1.5 mm with a slice profile of 0.3-1.25 mm, noise to 10-60 "
                 "HU, a smooth deformation of the scene up to %g mm per term at wavelengths %g-%g mm and a stretch "
                 "of its proportions by up to +-%g (the nodes move with it); share of randomised draws %g (the "
                 "others are the plain augmented crops).\n" % (a.dr_deform_mm, a.dr_wave_mm[0], a.dr_wave_mm[1],
                                                                a.dr_scale, a.domain_rand_prob))
    L.append("## Training\n")
    L.append("Seed %d, Adam, one-cycle lr max %g, batch %d, UNet base %d, %d levels, loss = paper eq. 1 "
             "(node MSE in mm^2 + mean-curvature term over quad-edge neighbours, weight 1:1). "
             "UNet epochs %d of %d requested (%d steps/epoch)%s; exported weights: epoch %d (lowest validation mean "
             "node distance); localiser %d epochs (trained by the same command; a --resume run reuses the seeded localiser checkpoint). UNet training %.1f min (sum of epoch times, across resumes), 1 torch thread.\n"
             % (a.seed, a.lr, a.batch, a.base, a.levels, len(hist), a.epochs, spe,
                " — STOPPED EARLY by --max-minutes" if stopped else "", a.best_epoch, a.loc_epochs,
                sum(h["seconds"] for h in hist) / 60))
    if a.init_from:
        ih = a.init_history
        L.append("Fine-tuned: the UNet started from `%s` (%d earlier epochs, %.1f min, best validation %.3f mm on "
                 "its own ground truth) and %s; the epochs above are the fine-tuning on the ground truth in "
                 "`%s/gt` only.\n"
                 % (a.init_from, len(ih), sum(h["seconds"] for h in ih) / 60,
                    min(h["val_mean_node_dist_mm"] for h in ih) if ih else float("nan"),
                    "the localiser was trained afresh on this run's data (--retrain-localiser, %d epochs)" % a.loc_epochs
                    if a.retrain_localiser else "the localiser is that file's, unchanged (its curve below is the "
                    "earlier run's)", a.work))
    L.append("### Loss curve (UNet-Disp)\n")
    L.append("| epoch | train loss | train geom (mm^2) | train mc | val loss | val mean node dist (mm) | s |")
    L.append("|---|---|---|---|---|---|---|")
    for h in hist:
        L.append("| %d | %.3f | %.3f | %.3f | %.3f | %.3f | %.0f |" % (h["epoch"], h["train_loss"], h["train_geom"],
                 h["train_mc"], h["val_loss"], h["val_mean_node_dist_mm"], h["seconds"]))
    L.append("\n### Localiser\n")
    L.append("| epoch | train loss | val centre error (mm) |\n|---|---|---|")
    for h in loc_hist[:: max(1, len(loc_hist) // 10)] + ([loc_hist[-1]] if loc_hist else []):
        L.append("| %d | %.5f | %.2f |" % (h["epoch"], h["train_loss"], h["val_centre_err_mm"]))
    L.append("\n## Metrics (PyTorch, crops at the true centre)\n")
    L.append("- Mean node distance to ground truth (APPD over corresponding nodes): val %.3f mm, test %.3f mm; "
             "the initial template alone: val %.3f mm.\n" % (vd, td, d0))
    L.append("- Eq. 1 loss: val %.3f, test %.3f.\n" % (vl, tl))
    L.append("- Localiser centre error: val %.2f +- %.2f mm, test %.2f +- %.2f mm.\n"
             % (np.mean(loc_val), np.std(loc_val), np.mean(loc_test), np.std(loc_test)))
    L.append("The full pipeline (C, OpenCV dnn, localised crops) on the test split is in "
             "Testing/Benchmarks/results/unetdisp.md.\n")
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    main()
