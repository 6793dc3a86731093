#!/usr/bin/python3
"""The paper's comparison (Tables 1 and 2) of the four settings on the test split, in one command.

  /usr/bin/python3 Testing/Benchmarks/evaluate_models.py --avm build/bin/avm --work WORK \
      [--models Resources/Models] [--out Testing/Benchmarks/results/models.md] [--gcn-path auto|c|torch]

For every test case (WORK/npy/*.npz with split "test"; CT from WORK/cohort/<case>/ct.nii.gz):
  UNetDisp-QuadMesh    `avm infer --ct CT --model avm_unetdisp.onnx --out P.vtp --save-crop crop.raw`
  UNetGCN-* (3)        `avm infer --ct CT --model avm_unetgcn_<s>.onnx --out P.vtp` (the C path,
                       --gcn-path c/auto) or, with --gcn-path torch (or auto when the C path fails), the
                       PyTorch model (avm_unetgcn_<s>_weights.pt) on the same localised crop that avm infer
                       saved, written into the UNet-Disp prediction's .vtp (same template arrays, points
                       replaced). auto also runs PyTorch on the C path's crop and reports the C-PyTorch
                       node difference.
then `avm evaluate --mesh P.vtp --reference WORK/gt/<case>.vtk --json` (APPD, Chamfer, HD per region,
landmark errors, Verdict quality). Writes the tables (mean and std over the test cases, best mean per
row in bold), the Verdict summary per setting, the budgets from the model cards, and the inference
speeds to --out: CT to mesh from avm infer --timings (a fresh process per case), and for UNet-GCN the
network step (crop in memory -> nodes) C vs PyTorch on the same crop and weights, measured as
bench_unetgcn.py defines it (time_network_step there): warm, model loaded once, C 1 thread, PyTorch
1 thread, C 2 threads (and PyTorch 2 threads on the first --speed-two-thread-cases cases) back to
back per case in a rotated order, --speed-repeats timed calls each after an untimed one.
"""
import argparse, glob, json, os, re, subprocess, sys, time
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "Resources", "Training"))

SETTINGS = [("UNetDisp-QuadMesh", "avm_unetdisp", None),
            ("UNetGCN-QuadMesh", "avm_unetgcn_quad", "quad"),
            ("UNetGCN-TriMesh-Add", "avm_unetgcn_triadd", "tri-add"),
            ("UNetGCN-TriMesh-Mul", "avm_unetgcn_trimul", "tri-mul")]
REGIONS = ["leaflet0", "leaflet1", "leaflet2", "wall", "whole"]
LANDMARKS = ["H0", "H1", "H2", "C01", "C12", "C20"]
QUALITY = ["scaled_jacobian", "aspect_ratio", "skew", "warpage", "min_angle", "max_angle", "taper", "stretch"]


def run(cmd, check=True):
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if check and r.returncode != 0:
        raise RuntimeError("%s failed (%d): %s" % (" ".join(cmd), r.returncode, r.stderr.strip()[-500:]))
    return r


class TorchGCN:
    def __init__(self, models, stem):
        import torch
        import avm_net_common as C
        import avm_gcn as G
        self.torch, self.C, self.G = torch, C, G
        meta = json.load(open(os.path.join(models, stem + ".json")))
        w = torch.load(os.path.join(models, stem + "_weights.pt"))
        cfg = w["config"]
        quads = read_template_quads()
        self.tmpl = torch.from_numpy(np.fromfile(os.path.join(models, meta["nodes_file"]), "<f4").reshape(-1, 3).copy())
        self.net = G.UNetGCN(C.neighbour_edges(quads), self.tmpl.shape[0], size=cfg["crop"], base=cfg["base"],
                             hidden=cfg["hidden"], residual=cfg["residual"], disp_scale=cfg["disp_scale"])
        self.net.load_state_dict(w["net"]); self.net.eval()

    def predict(self, crop):
        """crop [S][S][S] float32 -> (N,3) crop-normalised nodes, seconds (CNN + GCN)."""
        torch = self.torch
        with torch.no_grad():
            t = time.perf_counter()
            u = self.net(torch.from_numpy(crop)[None, None], self.tmpl)[-1][0].numpy()
            return u.astype(np.float64), time.perf_counter() - t


def read_template_quads():
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(os.path.join(ROOT, "Resources", "Templates", "avm_template_default.vtp")); r.Update()
    return vtk_to_numpy(r.GetOutput().GetPolys().GetConnectivityArray()).reshape(-1, 4).astype(np.int64)


def read_points(path):
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    r = vtk.vtkXMLPolyDataReader(); r.SetFileName(path); r.Update()
    return vtk_to_numpy(r.GetOutput().GetPoints().GetData()).astype(np.float64)


def write_with_points(src, dst, xyz):
    """Copy of the .vtp src (the template's arrays, a UNet-Disp prediction) with its points replaced."""
    import vtk
    from vtk.util.numpy_support import numpy_to_vtk
    r = vtk.vtkXMLPolyDataReader(); r.SetFileName(src); r.Update()
    p = vtk.vtkPolyData(); p.DeepCopy(r.GetOutput())
    assert p.GetNumberOfPoints() == len(xyz)
    pts = vtk.vtkPoints(); pts.SetData(numpy_to_vtk(np.ascontiguousarray(xyz, dtype=np.float64), deep=1))
    p.SetPoints(pts)
    w = vtk.vtkXMLPolyDataWriter(); w.SetFileName(dst + ".tmp.vtp"); w.SetInputData(p); w.SetDataModeToBinary()
    if not w.Write():
        raise RuntimeError("cannot write " + dst)
    os.replace(dst + ".tmp.vtp", dst)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--avm", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--models", default=os.path.join(ROOT, "Resources", "Models"))
    ap.add_argument("--out", default=os.path.join(HERE, "results", "models.md"))
    ap.add_argument("--tmp", default="", help="predictions and JSON (default WORK/eval_models)")
    ap.add_argument("--gcn-path", default="auto", choices=["auto", "c", "torch"])
    ap.add_argument("--limit", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1, help="parallel avm evaluate runs")
    ap.add_argument("--speed-repeats", type=int, default=3, help="timed warm network-step calls per configuration")
    ap.add_argument("--speed-two-thread-cases", type=int, default=3, help="PyTorch at 2 threads on this many cases")
    a = ap.parse_args()
    load_start = os.getloadavg()
    import torch
    torch.set_num_threads(1)
    import avm_net_common as C
    tmp = a.tmp or os.path.join(a.work, "eval_models")
    os.makedirs(tmp, exist_ok=True)
    cases = [os.path.basename(f)[:-4] for f in sorted(glob.glob(os.path.join(a.work, "npy", "case_*.npz")))
             if str(np.load(f)["split"]) == "test"]
    if a.limit:
        cases = cases[:a.limit]
    present = [s for s in SETTINGS if os.path.exists(os.path.join(a.models, s[1] + ".onnx"))]
    torch_models = {s[1]: TorchGCN(a.models, s[1]) for s in present
                    if s[2] and os.path.exists(os.path.join(a.models, s[1] + "_weights.pt"))}
    import bench_unetgcn as B   # the network-step timing shared with the UNet-GCN benchmark
    c_models = {}
    path_used = {}
    res = {s[0]: {} for s in present}
    times = {s[0]: dict(c=[], torch=[], warm=[]) for s in present}
    c_vs_torch = {s[0]: [] for s in present}
    jobs = []
    t_start = time.time()
    for ci, case in enumerate(cases):
        ct = os.path.join(a.work, "cohort", case, "ct.nii.gz")
        cd = os.path.join(tmp, case); os.makedirs(cd, exist_ok=True)
        ud = os.path.join(cd, "avm_unetdisp.vtp")
        crop_file = os.path.join(cd, "crop.raw")
        r = run([a.avm, "infer", "--ct", ct, "--model", os.path.join(a.models, "avm_unetdisp.onnx"), "--out", ud,
                 "--save-crop", crop_file, "--timings"])
        times["UNetDisp-QuadMesh"]["c"].append(json.loads(r.stdout.strip().splitlines()[-1]))
        centre = np.array(json.load(open(crop_file + ".json"))["centre_lps_mm"])
        crop = np.fromfile(crop_file, "<f4").reshape(C.CROP, C.CROP, C.CROP)
        jobs.append(("UNetDisp-QuadMesh", case, ud))
        for name, stem, setting in present[1:]:
            out = os.path.join(cd, stem + ".vtp")
            used = None
            if a.gcn_path in ("auto", "c"):
                cf = os.path.join(cd, stem + "_crop.raw")
                r = run([a.avm, "infer", "--ct", ct, "--model", os.path.join(a.models, stem + ".onnx"), "--out", out,
                         "--timings", "--save-crop", cf], check=(a.gcn_path == "c"))
                if r.returncode == 0:
                    used = "c"
                    times[name]["c"].append(json.loads(r.stdout.strip().splitlines()[-1]))
                    if stem in torch_models:   # C against PyTorch on the C path's own crop
                        ccrop = np.fromfile(cf, "<f4").reshape(C.CROP, C.CROP, C.CROP)
                        cc = np.array(json.load(open(cf + ".json"))["centre_lps_mm"])
                        u, sec = torch_models[stem].predict(ccrop)
                        times[name]["torch"].append(sec)
                        c_vs_torch[name].append(float(np.abs(read_points(out) - C.crop_norm_to_lps(u, cc)).max()))
                        if stem not in c_models:
                            c_models[stem] = B.CInfer(a.avm, os.path.join(a.models, stem + ".onnx"))
                        configs = [("c", 1), ("torch", 1), ("c", 2)] + \
                            ([("torch", 2)] if ci < a.speed_two_thread_cases else [])
                        tm = torch_models[stem]
                        w, _, _ = B.time_network_step(c_models[stem], tm.net, tm.tmpl, ccrop.reshape(-1), cc,
                                                      B.rotated(configs, ci), a.speed_repeats)
                        times[name]["warm"].append({"%s%d" % k: v for k, v in w.items()})  # JSON keys
                else:
                    print("%s %s: C path failed (%s); PyTorch instead" % (case, stem, r.stderr.strip()[-200:]), flush=True)
            if used is None:
                u, sec = torch_models[stem].predict(crop)
                times[name]["torch"].append(sec)
                write_with_points(ud, out, C.crop_norm_to_lps(u, centre))
                used = "torch"
            path_used.setdefault(name, set()).add(used)
            jobs.append((name, case, out))
        print("%s predicted (%.0f s)" % (case, time.time() - t_start), flush=True)

    def evaluate(job):
        name, case, mesh = job
        js = mesh[:-4] + "_eval.json"
        run([a.avm, "evaluate", "--mesh", mesh, "--reference", os.path.join(a.work, "gt", case + ".vtk"),
             "--json", js, "--quiet"])
        return name, case, json.load(open(js))
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(a.jobs) as ex:
        for name, case, j in ex.map(evaluate, jobs):
            res[name][case] = j
    # ground-truth quality for reference
    gtq = []
    for case in cases[:8]:
        js = os.path.join(tmp, case, "gt_eval.json")
        if not os.path.exists(js):
            run([a.avm, "evaluate", "--mesh", os.path.join(a.work, "gt", case + ".vtk"), "--reference",
                 os.path.join(a.work, "gt", case + ".vtk"), "--json", js, "--quiet"])
        gtq.append(json.load(open(js)))
    a.load_start = load_start
    md = report(a, cases, present, res, times, c_vs_torch, path_used, gtq, time.time() - t_start)
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    with open(a.out + ".tmp", "w") as f:
        f.write(md)
    os.replace(a.out + ".tmp", a.out)
    with open(os.path.join(tmp, "all_results.json"), "w") as f:
        json.dump(dict(cases=cases, results=res, times=times, c_vs_torch=c_vs_torch,
                       path_used={k: sorted(v) for k, v in path_used.items()}), f)
    print("wrote", a.out)


def ms(vals):
    v = np.array(vals, dtype=np.float64)
    return float(v.mean()), float(v.std())


def table(rows, names, fmt="%.3f", landmarks=False):
    """rows: list of (label, metric, [values per setting (list over cases)]). Best (lowest) mean in bold."""
    first = "| Landmark | " if landmarks else "| Region | metric | "
    L = [first + " | ".join("%s mean | std" % n for n in names) + " |",
         ("|---|" if landmarks else "|---|---|") + "---|---|" * len(names)]
    for label, metric, per in rows:
        stats = [ms(v) if len(v) else (float("nan"), float("nan")) for v in per]
        best = int(np.nanargmin([s[0] for s in stats]))
        cells = []
        for i, (m, s) in enumerate(stats):
            cells.append(("**" + fmt % m + "**" if i == best else fmt % m) + " | " + fmt % s)
        L.append(("| %s | %s |" % (label, " | ".join(cells))) if landmarks else
                 ("| %s | %s | %s |" % (label, metric, " | ".join(cells))))
    return L


def card_budget(models, stem):
    p = os.path.join(models, stem + "_card.md")
    if not os.path.exists(p):
        return "no card"
    t = open(p).read()
    m = re.search(r"## Training(?: budget)?\n\n(.*?)\n", t, re.S)
    return m.group(1).strip() if m else "see card"


def report(a, cases, present, res, times, cvt, path_used, gtq, seconds):
    names = [s[0] for s in present]
    L = ["# The paper's comparison on the synthetic cohort: Tables 1 and 2, mesh quality, speed\n",
         "Written by `Testing/Benchmarks/evaluate_models.py --avm %s --work %s` (%.0f min). Machine: `nproc` = %s, "
         "load average at the end %s, %s.\n"
         % (a.avm, a.work, seconds / 60, os.cpu_count(), open("/proc/loadavg").read().split()[:3],
            time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())),
         "Test split: %d cases (%s .. %s). Every prediction goes from the CT through the shipped localiser, the crop "
         "and the network; metrics by `avm evaluate --reference <the fitted quad ground truth>` (point-to-surface "
         "Chamfer = 1/2 (mean P->G + mean G->P), HD = max of both, APPD = mean node distance; mm).\n"
         % (len(cases), cases[0] if cases else "-", cases[-1] if cases else "-")]
    L.append("Inference path per setting: " + "; ".join(
        "%s: %s" % (n, "C (avm infer, OpenCV dnn)" if n == "UNetDisp-QuadMesh" else
                    " + ".join({"c": "C (avm infer: OpenCV dnn CNN + C graph convolutions)",
                                "torch": "PyTorch on avm infer's localised crop, written into the template's .vtp"}[u]
                               for u in sorted(path_used.get(n, []))))
        for n in names) + ".\n")
    L.append("## Table 1: surface accuracy (mm), mean and std over the test cases; best mean per row in bold\n")
    rows = []
    for reg in REGIONS:
        for met, key in (("APPD", "appd"), ("Chamfer", "chamfer"), ("HD", "hausdorff")):
            rows.append((reg, met, [[res[n][c]["regions"][reg][key] for c in cases if c in res[n]] for n in names]))
    L += table(rows, names)
    L.append("\n## Table 2: landmark errors (mm), mean and std; best mean per row in bold\n")
    rows = [("Landmark-" + lm, "", [[res[n][c]["landmarks"][lm]["error"] for c in cases if c in res[n]] for n in names])
            for lm in LANDMARKS]
    L += table(rows, names, landmarks=True)
    # claim
    if "UNetGCN-QuadMesh" in names:
        q = ms([res["UNetGCN-QuadMesh"][c]["regions"]["whole"]["appd"] for c in cases])[0]
        L.append("\n## The paper's claim (about 20-25% lower whole-valve APPD with quad training)\n")
        for n in names:
            if n.startswith("UNetGCN-Tri"):
                t = ms([res[n][c]["regions"]["whole"]["appd"] for c in cases])[0]
                L.append("- UNetGCN-QuadMesh %.3f mm vs %s %.3f mm: %.1f%% %s." % (
                    q, n, t, 100 * abs(t - q) / t, "lower (quad better)" if q < t else "HIGHER (quad worse)"))
        if "UNetDisp-QuadMesh" in names:
            u = ms([res["UNetDisp-QuadMesh"][c]["regions"]["whole"]["appd"] for c in cases])[0]
            L.append("- UNetDisp-QuadMesh %.3f mm." % u)
        L.append("")
    L.append("## Mesh quality (Verdict, vtkMeshQuality) of the predictions, whole mesh\n")
    L.append("Per setting: the mean over the test cases of each metric's per-mesh median, and in brackets the mean "
             "fraction of quads inside Verdict's acceptable range; inverted quads = scaled Jacobian <= 0 (mean count "
             "of 9432). The fitted ground truth (first %d test cases) for reference.\n" % len(gtq))
    hdr = ["setting"] + QUALITY + ["inverted quads"]
    L.append("| " + " | ".join(hdr) + " |")
    L.append("|" + "---|" * len(hdr))

    def qrow(label, js):
        cells = [label]
        for q in QUALITY:
            med = np.mean([j["regions"]["whole"]["quality"][q]["median"] for j in js])
            ok = np.mean([j["regions"]["whole"]["quality"][q]["fraction_acceptable"] for j in js])
            cells.append("%.3f (%.0f%%)" % (med, 100 * ok))
        cells.append("%.0f" % np.mean([j["regions"]["whole"]["inverted_cells"] for j in js]))
        return "| " + " | ".join(cells) + " |"
    for n in names:
        L.append(qrow(n, [res[n][c] for c in cases if c in res[n]]))
    L.append(qrow("fitted ground truth", gtq))
    L.append("\n## Training budgets (from the model cards)\n")
    for n, stem, _ in present:
        L.append("- %s (`%s`): %s\n" % (n, stem, card_budget(a.models, stem)))
    L.append("## Inference speed (this run, machine shared; per case)\n")
    import bench_unetgcn as B
    L.append("Load average at the start of the run %s, at the end %s. Thread settings: %s; %s. `avm infer` runs with "
             "its default (2 OpenCV threads). Network step = the crop in memory -> the nodes (C: "
             "avm_infer_nodes_from_crop, OpenCV dnn CNN + C graph blocks + mapping; PyTorch: CNN + graph blocks, "
             "same weights, same crop); warm = model loaded once, per case the median of %d calls after an untimed "
             "one, then the median over the cases, C and PyTorch back to back per case (bench_unetgcn.py's "
             "definition); cold = `avm infer`'s one call in its fresh process.\n"
             % (", ".join("%.2f" % v for v in a.load_start), ", ".join("%.2f" % v for v in os.getloadavg()),
                B.opencv_settings(a.avm), B.thread_settings(), a.speed_repeats))
    med = B.med
    for n in names:
        tc = times[n]["c"]
        if tc:
            tot = [t.get("total_s", float("nan")) for t in tc]
            net = [t.get("unet_s", t.get("network_s", float("nan"))) for t in tc]
            L.append("- %s, C `avm infer` total from CT: median %.3f s (min %.3f, max %.3f); network step, cold (the "
                     "one call of that fresh process, 2 threads) median %.3f s; keys: %s."
                     % (n, np.median(tot), np.min(tot), np.max(tot), np.nanmedian(net), ", ".join(sorted(tc[0]))))
        warm = times[n].get("warm", [])
        if warm:
            c1, t1, c2, t2 = ([med(w[key]["t"]) for w in warm if key in w] for key in ("c1", "torch1", "c2", "torch2"))
            line = ("- %s, network step warm, same crop and weights (%d cases): C 1 thread median %.3f s, PyTorch "
                    "1 thread %.3f s (PyTorch / C = %.2fx); C 2 threads %.3f s" % (n, len(c1), med(c1), med(t1),
                                                                                  med(t1) / med(c1), med(c2)))
            if t2:
                k = len(t2)
                bc = min(med(c1[:k]), med(c2[:k]))
                bt = min(med(t1[:k]), med(t2))
                line += ("; PyTorch 2 threads %.3f s (first %d cases); each at its best thread count on those cases: "
                         "C %.3f s, PyTorch %.3f s (PyTorch / C = %.2fx)" % (med(t2), k, bc, bt, bt / bc))
            L.append(line + ".")
        if cvt[n]:
            L.append("- %s: C vs PyTorch on the same crop, max node difference over the test cases %.2e mm." % (n, max(cvt[n])))
    L.append("")
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    main()
