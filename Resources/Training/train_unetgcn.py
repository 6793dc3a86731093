#!/usr/bin/python3
"""Train one UNet-GCN setting of the paper's comparison from scratch (seeded), or fine-tune it from
earlier weights (--init-from), export, write its card.

  /usr/bin/python3 Resources/Training/train_unetgcn.py --setting quad|tri-add|tri-mul --work WORK \
      --out Resources/Models [--tri WORK/gcn_tri] [--epochs E] [--max-minutes 25] [--seed 1] \
      [--init-from OLD/avm_unetgcn_<s>_weights.pt --lr 5e-4]

Settings (the template quad mesh and its initial nodes are the same in all three, as in the paper):
  quad     UNetGCN-QuadMesh: paper eq. 1 (node MSE + mean-curvature term, mm^2) on the fitted quad
           ground truth (node correspondence)
  tri-add  UNetGCN-TriMesh-Add: eq. 3, lambda_1..4 (Chamfer, normal, edge, Laplacian) =
           MeshDeformNet's loss weights, on the unstructured target surfaces (prepare_tri.py)
  tri-mul  UNetGCN-TriMesh-Mul: eq. 4, MeshDeformNet's product of the four terms raised to those weights
The loss is applied to each of the three deformation blocks' outputs and summed (deep supervision,
as MeshDeformNet does), identically in every setting.

Data: WORK/npy/*.npz (prepare_data.py: 4 jittered crops per training case, 1 per val/test case) and,
for tri-*, --tri (prepare_tri.py). Budget (the same for all settings and UNet-Disp): 1 torch thread,
batch 2, Adam with a one-cycle lr, at most --epochs epochs and at most --max-minutes of training wall
time; the one-cycle schedule is planned for the epochs that fit in the time (measured from a short
timing probe) and the loop also stops before an epoch that would overrun. Model selection: the epoch
with the lowest validation mean node distance (APPD, crops at the true centre) in every setting.

Writes to --out: avm_unetgcn_<s>.{onnx,safetensors,json} (GCN_SPEC.md), avm_unetgcn_nodes.bin (the
initial nodes: the mean training ground truth in crop coordinates), avm_unetgcn_<s>_weights.pt,
avm_unetgcn_<s>_card.md, avm_unetgcn_<s>_history.json. Log and checkpoint: --log-dir
(default WORK/gcn_<setting>).
"""
import argparse, glob, json, os, sys, time
import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import avm_data_stats
import avm_net_common as C
import avm_train_common
import avm_nets as N
import avm_gcn as G

STEM = {"quad": "avm_unetgcn_quad", "tri-add": "avm_unetgcn_triadd", "tri-mul": "avm_unetgcn_trimul"}
NAME = {"quad": "UNetGCN-QuadMesh", "tri-add": "UNetGCN-TriMesh-Add", "tri-mul": "UNetGCN-TriMesh-Mul"}


def load(work, tri_dir, need_tri, limit):
    data = {"train": [], "val": [], "test": []}
    for f in sorted(glob.glob(os.path.join(work, "npy", "case_*.npz"))):
        z = np.load(f)
        case = os.path.basename(f)[:-4]
        d = dict(case=case, centre=z["centre"], crops=z["crops"], nodes=z["nodes"])
        if need_tri:
            t = np.load(os.path.join(tri_dir, case + ".npz"))
            d["tri_pts"], d["tri_nrm"] = t["points"], t["normals"]
        data[str(z["split"])].append(d)
    if limit:
        data = {k: v[:limit] for k, v in data.items()}
    return data


def appearance_randomised(x, rng):
    """Crops [B, 32, 32, 32] (normalised) with a randomised look, per crop: contrast about the crop's median
    scaled by 0.7-1.3 and offset by -100..+100 HU, a Gaussian blur of 0-0.8 voxels (0-1.5 mm), white noise of
    0-40 HU; in HU (the normalisation's inverse), then normalised and clamped again. Only the appearance
    changes, so quad and tri targets stay valid."""
    import torch.nn.functional as F
    span = C.HU_MAX - C.HU_MIN
    out = []
    for c in x:
        hu = (c + 1.0) / 2.0 * span + C.HU_MIN
        med = float(hu.median())
        hu = med + rng.uniform(0.7, 1.3) * (hu - med) + rng.uniform(-100.0, 100.0)
        sig = rng.uniform(0.0, 0.8)
        if sig > 0.2:
            r = int(np.ceil(2.5 * sig)); t = np.arange(-r, r + 1)
            k = torch.from_numpy(np.exp(-0.5 * (t / sig) ** 2).astype(np.float32)); k /= k.sum()
            v = hu[None, None]
            v = F.conv3d(F.pad(v, (r, r, 0, 0, 0, 0), mode="replicate"), k.view(1, 1, 1, 1, -1))
            v = F.conv3d(F.pad(v, (0, 0, r, r, 0, 0), mode="replicate"), k.view(1, 1, 1, -1, 1))
            v = F.conv3d(F.pad(v, (0, 0, 0, 0, r, r), mode="replicate"), k.view(1, 1, -1, 1, 1))
            hu = v[0, 0]
        hu = hu + torch.from_numpy(rng.normal(0.0, rng.uniform(0.0, 40.0), hu.shape).astype(np.float32))
        out.append(torch.clamp((hu - C.HU_MIN) / span, 0.0, 1.0) * 2.0 - 1.0)
    return torch.stack(out)


def template_components(quads):
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "Templates",
                               "avm_template_default.vtp"))
    r.Update()
    p = r.GetOutput()
    tq = vtk_to_numpy(p.GetPolys().GetConnectivityArray()).reshape(-1, 4)
    assert np.array_equal(tq, quads), "the ground-truth quads are not the default template's"
    cc = vtk_to_numpy(p.GetCellData().GetArray("ComponentId"))
    comp = np.zeros(p.GetNumberOfPoints(), np.int64)
    comp[quads.ravel()] = np.repeat(cc, 4)
    return comp


def metrics(net, cases, tmpl, comp):
    """Mean over cases of the mean node distance (mm, final block) and of the per-component
    symmetric Chamfer (mean node->target-sample distance and back, mm; tri cases only)."""
    net.eval(); dist, cham = [], []
    with torch.no_grad():
        for d in cases:
            u = net(torch.from_numpy(d["crops"][:1])[:, None], tmpl)[-1][0]
            t = torch.from_numpy(d["nodes"][0])
            dist.append(float((u - t).norm(dim=-1).mean() * C.HALF))
            if "tri_pts" in d:
                c = []
                for k in range(4):
                    p = u[comp == k] * C.HALF
                    g = torch.from_numpy(d["tri_pts"][k])
                    c.append(0.5 * (G.nn_sq(p, g)[0].sqrt().mean() + G.nn_sq(g, p)[0].sqrt().mean()))
                cham.append(float(torch.stack(c).mean()))
    return float(np.mean(dist)), (float(np.mean(cham)) if cham else float("nan"))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--setting", required=True, choices=sorted(STEM))
    ap.add_argument("--work", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--manifest", default="", help="train on a lab's own cohort: a CSV of CTs and fitted meshes or case "
                    "folders (avm_manifest.py); WORK is filled from it (the quad setting: the tri settings also "
                    "need prepare_tri.py's surfaces)")
    ap.add_argument("--avm", default="", help="the avm executable (--manifest rows that must be fitted first)")
    ap.add_argument("--tri", default="", help="prepare_tri.py output (default WORK/gcn_tri)")
    ap.add_argument("--log-dir", default="")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--epochs", type=int, default=12, help="at most this many epochs (UNet-Disp's count)")
    ap.add_argument("--max-minutes", type=float, default=25.0, help="training wall-time budget")
    ap.add_argument("--batch", type=int, default=2)
    ap.add_argument("--lr", type=float, default=2e-3)
    ap.add_argument("--base", type=int, default=8)
    ap.add_argument("--probe-steps", type=int, default=12)
    ap.add_argument("--steps", type=int, default=0, help="control runs: a one-cycle schedule over exactly this many "
                    "steps (less than one epoch), no timing probe")
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--card-only", action="store_true", help="rewrite the model card in --out from the exported "
                    "weights and history of a finished run (metrics recomputed; no training)")
    ap.add_argument("--limit", type=int, default=0, help="development: at most this many cases per split")
    ap.add_argument("--appearance-rand", action="store_true", help="randomise each training crop's look (contrast, "
                    "offset, blur, noise: appearance_randomised; the geometry and targets are unchanged), the same "
                    "draws for every setting (seeded)")
    ap.add_argument("--init-from", default="", help="fine-tune: start the network from this avm_unetgcn_<s>_weights.pt "
                    "(same architecture) instead of the seeded initialisation; its _history.json beside it is quoted "
                    "in the card. Give it a copy: --out's files of the same setting are overwritten")
    a = ap.parse_args()
    if a.init_from and not os.path.isfile(a.init_from):
        ap.error("--init-from %s: no such file (an avm_unetgcn_<setting>_weights.pt is expected)" % a.init_from)
    if a.card_only:
        need = [os.path.join(a.out, STEM[a.setting] + x) for x in ("_weights.pt", "_history.json", ".json")]
        missing = [f for f in need if not os.path.isfile(f)]
        if missing:
            ap.error("--card-only: %s missing (the exported files of a finished run are needed)" % ", ".join(missing))
    torch.set_num_threads(1)
    torch.manual_seed(a.seed); np.random.seed(a.seed)
    tri = a.setting != "quad"
    a.tri = a.tri or os.path.join(a.work, "gcn_tri")
    a.log_dir = a.log_dir or os.path.join(a.work, "gcn_" + a.setting)
    os.makedirs(a.out, exist_ok=True); os.makedirs(a.log_dir, exist_ok=True)
    log = avm_train_common.open_log(os.path.join(a.log_dir, "train.log"))
    t0 = time.time()
    avm_train_common.prepare_manifest(a, "train_unetgcn.py", log)
    data = load(a.work, a.tri, tri, a.limit)
    log("setting %s: cases train %d val %d test %d" % ((a.setting,) + tuple(len(data[k]) for k in ("train", "val", "test"))))
    gt0 = sorted(glob.glob(os.path.join(a.work, "gt", "case_*.vtk")))[0]
    quads = C.read_vtk_quads(gt0)
    edges_np = C.neighbour_edges(quads)
    edges = torch.from_numpy(edges_np)
    comp = torch.from_numpy(template_components(quads))
    tmpl_np = np.mean([d["nodes"][0] for d in data["train"]], axis=0).astype(np.float32)
    tmpl = torch.from_numpy(tmpl_np)
    xs = np.concatenate([d["crops"] for d in data["train"]])
    ys = np.concatenate([d["nodes"] for d in data["train"]])
    owner = np.concatenate([[i] * len(d["crops"]) for i, d in enumerate(data["train"])])
    # crop k's centre minus the case centre (mm): nodes[k] = (x - centre - off_k) / HALF
    offs = np.concatenate([(d["nodes"][0, 0] - d["nodes"][:, 0]) * C.HALF for d in data["train"]]).astype(np.float32)
    log("training samples %d (crops per case %d); template nodes %d, edges %d"
        % (len(xs), len(xs) // max(1, len(data["train"])), len(tmpl_np), len(edges_np)))

    torch.manual_seed(a.seed)
    net = G.UNetGCN(edges_np, len(tmpl_np), size=C.CROP, base=a.base)
    tl = G.TriLoss(quads, edges_np, comp.numpy(), tmpl_np * C.HALF, net.nm) if tri else None
    if a.card_only:
        write_card_only(a, data, net, tmpl, tmpl_np, comp, steps_per_epoch=(len(xs) + a.batch - 1) // a.batch, log=log)
        return
    trees = None
    if tri:  # KD-trees of the target samples, once per case (case frame; crop k's queries are shifted by off_k)
        from scipy.spatial import cKDTree
        trees = [[cKDTree(d["tri_pts"][k].astype(np.float64)) for k in range(4)] for d in data["train"]]

    arng = np.random.default_rng(a.seed + 7919)  # appearance draws: the same sequence for every setting

    def batch_loss(idx):
        x = torch.from_numpy(xs[idx])
        if a.appearance_rand:
            x = appearance_randomised(x, arng)
        x = x[:, None]
        outs = net(x, tmpl)
        total, parts = 0.0, np.zeros(4)
        if not tri:
            t = torch.from_numpy(ys[idx]) * C.HALF
            for u in outs:
                l, lg, lm = N.loss_eq1(u * C.HALF, t, edges)
                total = total + l
            parts[:2] = [lg.item(), lm.item()]  # last block's terms
        else:
            targets = [[(torch.from_numpy(data["train"][owner[i]]["tri_pts"][k] - offs[i]),
                         torch.from_numpy(data["train"][owner[i]]["tri_nrm"][k]), trees[owner[i]][k], offs[i])
                        for k in range(4)] for i in idx]
            for u in outs:
                terms = tl.terms(u * C.HALF, targets)
                total = total + (G.loss_add(*terms) if a.setting == "tri-add" else G.loss_mul(*terms))
            parts[:] = [float(t) for t in terms]
        return total, parts

    steps_per_epoch = (len(xs) + a.batch - 1) // a.batch
    # timing probe on a throw-away copy: plan the one-cycle schedule for the epochs that fit
    planned = a.epochs
    planned_steps = 0   # 0: whole epochs
    if a.steps:
        planned, planned_steps = 1, a.steps
        log("--steps %d: one-cycle over %d steps of one epoch (%d steps)" % (a.steps, a.steps, steps_per_epoch))
    elif a.max_minutes and not a.resume and a.probe_steps:
        import copy
        keep = copy.deepcopy(net.state_dict())
        popt = torch.optim.Adam(net.parameters(), lr=1e-5)
        net.train(); tp = None
        for s in range(a.probe_steps):
            if s == 2:
                tp = time.time()
            l, _ = batch_loss(np.arange(2 * s, 2 * s + a.batch) % len(xs))
            popt.zero_grad(); l.backward(); popt.step()
        sps = (time.time() - tp) / (a.probe_steps - 2)
        net.load_state_dict(keep)
        vt = time.time(); metrics(net, data["val"], tmpl, comp); vt = time.time() - vt
        avail = a.max_minutes * 60 - (time.time() - t0)
        fit = int(avail / (sps * steps_per_epoch + vt))
        planned = max(1, min(a.epochs, fit))
        if fit < 1:   # not even one epoch fits: a one-cycle schedule over the steps that fit (partial epoch)
            planned_steps = max(10, int(0.97 * (avail - vt) / sps))
        log("probe: %.2f s/step, %.0f s validation -> %.1f min/epoch; planned epochs %d (cap %d, budget %.0f min)%s"
            % (sps, vt, (sps * steps_per_epoch + vt) / 60, planned, a.epochs, a.max_minutes,
               "" if fit >= 1 else "; less than one epoch fits: %d of %d steps" % (planned_steps, steps_per_epoch)))
    torch.manual_seed(a.seed)
    net = G.UNetGCN(edges_np, len(tmpl_np), size=C.CROP, base=a.base)
    if tri:
        tl.nm = net.nm
    if a.init_from:   # fine-tuning: same architecture, the earlier weights replace the seeded initialisation
        a.init_info = init_weights(a, net, data, tmpl, comp, log)
    opt = torch.optim.Adam(net.parameters(), lr=a.lr)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=a.lr, total_steps=planned_steps or planned * steps_per_epoch,
                                                pct_start=0.1)
    g = torch.Generator().manual_seed(a.seed + 1)
    hist, start_ep, stopped = [], 0, False
    cpath = os.path.join(a.log_dir, "ckpt.pt")
    if a.resume and os.path.exists(cpath):
        s = torch.load(cpath)
        net.load_state_dict(s["net"]); opt.load_state_dict(s["opt"]); sched.load_state_dict(s["sched"])
        g.set_state(s["gen"]); hist, start_ep, planned = s["hist"], s["epoch"], s["planned"]
        planned_steps = s.get("planned_steps", 0)
        log("resumed at epoch %d" % start_ep)
    t_train = time.time() - sum(h["seconds"] for h in hist)
    best = dict(dist=float("inf"), epoch=0, state=None)
    for h in hist:
        if h["val_mean_node_dist_mm"] < best["dist"]:
            best = dict(dist=h["val_mean_node_dist_mm"], epoch=h["epoch"], state=None)
    if start_ep and os.path.exists(cpath + ".best"):
        best["state"] = torch.load(cpath + ".best")
    for ep in range(start_ep, planned):
        net.train(); perm = torch.randperm(len(xs), generator=g); te = time.time()
        tot, parts = 0.0, np.zeros(4)
        nseen = 0
        for si, i in enumerate(range(0, len(xs), a.batch)):
            if planned_steps and si >= planned_steps:
                break
            idx = perm[i:i + a.batch].numpy(); nseen += len(idx)
            loss, p = batch_loss(idx)
            opt.zero_grad(); loss.backward(); opt.step(); sched.step()
            tot += loss.item() * len(idx); parts += p * len(idx)
        vd, vc = metrics(net, data["val"], tmpl, comp)
        sec = time.time() - te
        parts /= nseen
        hist.append(dict(epoch=ep + 1, steps=(nseen + a.batch - 1) // a.batch, train_loss=tot / nseen, train_terms=parts.tolist(), val_mean_node_dist_mm=vd,
                         val_chamfer_mm=vc, seconds=sec))
        log("epoch %d/%d loss %.4f terms %s val node dist %.3f mm val chamfer %.3f mm  %.0f s"
            % (ep + 1, planned, tot / nseen, np.array2string(parts, precision=3), vd, vc, sec))
        if vd < best["dist"]:
            best = dict(dist=vd, epoch=ep + 1, state={k: v.detach().clone() for k, v in net.state_dict().items()})
            torch.save(best["state"], cpath + ".best")
        torch.save(dict(net=net.state_dict(), opt=opt.state_dict(), sched=sched.state_dict(), gen=g.get_state(),
                        hist=hist, epoch=ep + 1, planned=planned, planned_steps=planned_steps), cpath + ".tmp")
        os.replace(cpath + ".tmp", cpath)
        elapsed = time.time() - t_train
        if a.max_minutes and ep + 1 < planned and elapsed + sec > a.max_minutes * 60:
            stopped = True
            log("stopped: another epoch (%.0f s) would exceed the %.0f-min budget (%.1f min used)"
                % (sec, a.max_minutes, elapsed / 60))
            break
    train_minutes = (time.time() - t_train) / 60
    if best["state"] is not None:
        net.load_state_dict(best["state"])
        log("exporting the weights of epoch %d (lowest val mean node distance %.3f mm)" % (best["epoch"], best["dist"]))
    vd, vc = metrics(net, data["val"], tmpl, comp)
    td, tc = metrics(net, data["test"], tmpl, comp)
    d0 = float(np.mean([np.linalg.norm(tmpl_np - d["nodes"][0], axis=1).mean() * C.HALF for d in data["val"]]))

    stem = STEM[a.setting]
    meta = G.export_model(net, tmpl_np, quads.shape[0], a.out, stem, "avm_unetgcn_nodes.bin",
                          extra=dict(setting=a.setting, model=NAME[a.setting], card=stem + "_card.md",
                                     training_data=avm_data_stats.training_data(
                                         a.work, data, dict(kind="precomputed crops (prepare_data.py: 4 per "
                                                            "training case, jitter +-4 mm)"))))
    torch.save(dict(net=net.state_dict(), config=dict(base=a.base, crop=C.CROP, hidden=list(net.hidden),
                                                      residual=net.residual, disp_scale=net.disp_scale)),
               os.path.join(a.out, stem + "_weights.pt"))
    with open(os.path.join(a.out, stem + "_history.json"), "w") as f:
        json.dump(dict(setting=a.setting, planned_epochs=planned, history=hist,
                       **({"init_from": a.init_info} if a.init_from else {})), f, indent=1)
    a.planned_steps = planned_steps
    card = write_card(a, data, hist, planned, stopped, best["epoch"], vd, vc, td, tc, d0, train_minutes,
                      steps_per_epoch, meta)
    card += "\n" + "\n".join(avm_data_stats.card_lines(meta["training_data"])) + "\n"
    with open(os.path.join(a.out, stem + "_card.md"), "w") as f:
        f.write(card)
    log("done: %.1f min training, %.1f min total" % (train_minutes, (time.time() - t0) / 60))


def init_weights(a, net, data, tmpl, comp, log):
    """--init-from: load the earlier weights into net (the architecture must match) and return what the card
    and the history record about them: path, sha256, the earlier run's epochs/steps (its _history.json, if
    beside it) and its validation APPD on this work dir's ground truth before any fine-tuning step."""
    import hashlib
    w = torch.load(a.init_from)
    cfg = w.get("config", {})
    mine = dict(base=a.base, crop=C.CROP, hidden=list(net.hidden), residual=net.residual, disp_scale=net.disp_scale)
    if any(cfg.get(k, v) != v for k, v in mine.items()):
        raise SystemExit("--init-from %s: architecture %s differs from this run's %s" % (a.init_from, cfg, mine))
    net.load_state_dict(w["net"])
    with open(a.init_from, "rb") as f:
        sha = hashlib.sha256(f.read()).hexdigest()
    hp = a.init_from[:-len("_weights.pt")] + "_history.json" if a.init_from.endswith("_weights.pt") else ""
    prev = json.load(open(hp)).get("history", []) if hp and os.path.isfile(hp) else []
    vd, _ = metrics(net, data["val"], tmpl, comp)
    info = dict(path=os.path.abspath(a.init_from), sha256=sha, epochs=len(prev), steps=sum(h.get("steps", 0) for h in prev),
                minutes=sum(h["seconds"] for h in prev) / 60,
                best_val_own_gt_mm=min((h["val_mean_node_dist_mm"] for h in prev), default=float("nan")),
                val_before_mm=vd)
    log("network initialised from %s (sha256 %s..., %d earlier epochs, %d steps); val node dist on this ground truth "
        "before fine-tuning %.3f mm" % (info["path"], sha[:12], info["epochs"], info["steps"], vd))
    return info


def write_card_only(a, data, net, tmpl, tmpl_np, comp, steps_per_epoch, log):
    """--card-only: the card of a finished run, from its exported files (the card text changed after the run)."""
    stem = STEM[a.setting]
    w = torch.load(os.path.join(a.out, stem + "_weights.pt"))
    net.load_state_dict(w["net"])
    with open(os.path.join(a.out, stem + "_history.json")) as f:
        h = json.load(f)
    with open(os.path.join(a.out, stem + ".json")) as f:
        meta = json.load(f)
    hist = h["history"]
    if "init_from" in h:
        a.init_from, a.init_info = h["init_from"]["path"], h["init_from"]
    best_ep = min(hist, key=lambda e: e["val_mean_node_dist_mm"])["epoch"]
    vd, vc = metrics(net, data["val"], tmpl, comp)
    td, tc = metrics(net, data["test"], tmpl, comp)
    d0 = float(np.mean([np.linalg.norm(tmpl_np - d["nodes"][0], axis=1).mean() * C.HALF for d in data["val"]]))
    a.planned_steps = 0
    card = write_card(a, data, hist, h["planned_epochs"], False, best_ep, vd, vc, td, tc, d0,
                      sum(e["seconds"] for e in hist) / 60, steps_per_epoch, meta)
    tmp = os.path.join(a.out, stem + "_card.md.tmp")
    with open(tmp, "w") as f:
        f.write(card)
    os.replace(tmp, os.path.join(a.out, stem + "_card.md"))
    log("card rewritten from the exported weights (val %.3f mm, test %.3f mm)" % (vd, td))


def write_card(a, data, hist, planned, stopped, best_ep, vd, vc, td, tc, d0, minutes, spe, meta):
    s = a.setting
    L = ["# Model card: %s (%s)\n" % (STEM[s], NAME[s]),
         "Written by Resources/Training/train_unetgcn.py --setting %s; do not edit by hand. "
         "Architecture and file formats: Resources/Training/GCN_SPEC.md.\n" % s,
         "## Data\n",
         "Synthetic cohort (`avm synth --count 172 --seed 1`, the paper's 121/19/32 split), work dir `%s`: "
         "train %d, val %d, test %d cases; %d training crops (32^3 at 1.875 mm, 4 per training case, centre "
         "jittered +-4 mm, the first at the true centre; prepare_data.py).\n"
         % (a.work, len(data["train"]), len(data["val"]), len(data["test"]),
            sum(len(d["crops"]) for d in data["train"]))]
    if getattr(a, "appearance_rand", False):
        L.append("Appearance randomisation (--appearance-rand, train_unetgcn.appearance_randomised), every training "
                 "crop, seeded alike for every setting: contrast about the crop's median x 0.7-1.3, offset -100..+100 "
                 "HU, Gaussian blur 0-1.5 mm, white noise 0-40 HU; geometry and targets unchanged.\n")
    if s == "quad":
        L.append("Targets: the `avm fit` quad meshes (template nodes, node correspondence).\n")
    else:
        L.append("Targets: the cohort's unstructured tri-mesh surfaces (wall, leaflet0..2 .vtp, no correspondence), "
                 "4000 points per component sampled uniformly by area with their triangle normals "
                 "(prepare_tri.py, `%s`); template component k is matched to target component k. The quad ground "
                 "truth is used only for model selection (validation APPD, the same criterion in every setting) "
                 "and for the initial template nodes shared by all settings.\n" % a.tri)
    L.append("## Model\n")
    L.append("UNet base %d (8-16-32-64, InstanceNorm, LeakyReLU 0.01) on the crop; 3 deformation blocks of Chebyshev "
             "K=1 graph convolutions (y = x W0 + mean_N(x) W1 + b) over the template's quad edges, hidden %s, %d "
             "residual unit(s) each, features sampled trilinearly at the nodes from (e3, d2), (d2, d1), (d1, d0); "
             "displacement x %.2f per block. Initial nodes: the mean training ground truth in crop coordinates "
             "(avm_unetgcn_nodes.bin, shared with the other settings).\n"
             % (a.base, "/".join(str(b["hidden"]) for b in meta["gcn"]["blocks"]),
                meta["gcn"]["blocks"][0]["residual_units"], meta["gcn"]["disp_scale"]))
    L.append("## Loss\n")
    if s == "quad":
        L.append("Paper eq. 1 on each block's output, summed: node MSE (mm^2) + mean-curvature term "
                 "(|sum_{j in N(i)} (v_j - v_i)|^2, quad-edge neighbours), weight 1:1 (avm_nets.loss_eq1). "
                 "Loss-curve terms: the last block's geom and mc.\n")
    else:
        lam = G.LAMBDA
        form = ("eq. 3: L = %.4f Chamfer + %.4f normal + %.4f edge + %.4f Laplacian"
                % (lam["chamfer"], lam["normal"], lam["edge"], lam["laplacian"]) if s == "tri-add" else
                "eq. 4 in MeshDeformNet's form: L = Chamfer^%.4f * normal^%.4f * edge^%.4f * Laplacian^%.4f"
                % (lam["chamfer"], lam["normal"], lam["edge"], lam["laplacian"]))
        L.append("%s, on each block's output, summed. Lambdas = MeshDeformNet's published loss weights (point "
                 "0.29336324, Laplacian 0.05, normal 0.46902252, edge 0.16859047; its README). Terms (avm_gcn.TriLoss, "
                 "mm, mean over the 4 components): Chamfer = mean_p min_g |p-g|^2 + mean_g min_p |g-p|^2; normal = "
                 "mean_p |n_p - n_g*|^2 (n_p the unit sum of the corner cross products (p1-p)x(p2-p) of p's quads, "
                 "g* the nearest target point; target normals agree in sign with the template's orientation on "
                 "93-100%% of nodes, so no flip); edge = mean over quad edges of | |p-k|^2 - mu^2 |, mu = the "
                 "component's mean edge length of the initial template; Laplacian = mean_p |p - mean_N(p)|^2. "
                 "Loss-curve terms: Chamfer, normal, edge, Laplacian of the last block.\n" % form)
    L.append("## Training budget\n")
    if a.max_minutes:
        plan = ("Epochs: %d run of %d planned (cap %d, --epochs; planned = what fits in %.0f min after a timing probe)%s"
                % (len(hist), planned, a.epochs, a.max_minutes, " — STOPPED EARLY by the time budget" if stopped else ""))
    else:   # --max-minutes 0: a fixed step count, the way the settings are compared at equal steps
        plan = ("Epochs: %d run of %d requested (--epochs %d --max-minutes 0: no time budget, a fixed number of "
                "steps, %d, so that every setting trained with this command takes the same number of optimiser steps)"
                % (len(hist), planned, a.epochs, sum(h["steps"] for h in hist)))
    L.append("Seed %d, Adam, one-cycle lr max %g (pct_start 0.1), batch %d, 1 torch thread. %s; %d steps/epoch. "
             "Training wall time %.1f min (without data loading and export). Exported weights: epoch %d (lowest "
             "validation mean node distance).%s\n"
             % (a.seed, a.lr, a.batch, plan, spe, minutes, best_ep,
                (" Less than one epoch fitted in the budget: the one-cycle schedule ran over %d of the %d steps of "
                 "one epoch (%d of %d training crops seen once)." % (a.planned_steps, spe, a.planned_steps * a.batch,
                                                                    spe * a.batch)) if a.planned_steps else ""))
    if a.init_from:
        i = a.init_info
        L.append("Fine-tuned: the network started from `%s` (sha256 %s...; %d earlier epochs, %d steps, %.1f min, best "
                 "validation APPD %.3f mm on its own ground truth) instead of the seeded initialisation; the %d epochs "
                 "and %d steps above are the fine-tuning on the ground truth in `%s/gt` only (validation APPD there "
                 "before the first fine-tuning step: %.3f mm). The initial nodes are this run's mean training ground "
                 "truth.\n"
                 % (i["path"], i["sha256"][:12], i["epochs"], i["steps"], i["minutes"], i["best_val_own_gt_mm"],
                    len(hist), sum(h["steps"] for h in hist), a.work, i["val_before_mm"]))
    L.append("### Loss curve\n")
    if s == "quad":
        L.append("| epoch | train loss (sum of 3 blocks) | geom (mm^2) | mc | val APPD (mm) | s |\n|---|---|---|---|---|---|")
        for h in hist:
            L.append("| %d | %.3f | %.3f | %.3f | %.3f | %.0f |" % (h["epoch"], h["train_loss"], h["train_terms"][0],
                                                             h["train_terms"][1], h["val_mean_node_dist_mm"], h["seconds"]))
    else:
        L.append("| epoch | train loss (sum of 3 blocks) | Chamfer | normal | edge | Laplacian | val APPD (mm) | val Chamfer (mm) | s |")
        L.append("|---|---|---|---|---|---|---|---|---|")
        for h in hist:
            t = h["train_terms"]
            L.append("| %d | %.4f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.0f |" % (
                h["epoch"], h["train_loss"], t[0], t[1], t[2], t[3], h["val_mean_node_dist_mm"], h["val_chamfer_mm"],
                h["seconds"]))
    L.append("\n## Metrics (PyTorch, crops at the true centre)\n")
    L.append("- Mean node distance to the quad ground truth (APPD): val %.3f mm, test %.3f mm; the initial "
             "template alone: val %.3f mm.\n" % (vd, td, d0))
    if s != "quad":
        L.append("- Symmetric node-to-target-points Chamfer (mm, mean over components): val %.3f, test %.3f.\n" % (vc, tc))
    L.append("The full pipeline on the test split (localised crops, `avm evaluate`) is in "
             "Testing/Benchmarks/results/models.md.\n")
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    main()
