#!/usr/bin/python3
"""UNet-GCN benchmark: CT-to-mesh time of `avm infer` (C: OpenCV dnn CNN + C graph convolutions),
the network part C vs PyTorch on the same weights and input, C-vs-PyTorch node agreement, peak
memory, and (trained models) accuracy in the paper's Tables 1-2 layout.

  /usr/bin/python3 Testing/Benchmarks/bench_unetgcn.py --avm build-gcnc/bin/avm --work WORK \
      [--model Resources/Models/avm_unetgcn_quad.onnx | --fixture DIR] [--out results/unetgcn.md]

WORK holds cohort/ (case_*/ct.nii.gz, truth.json with the split) and gt/ (fitted ground truth).
--model: a trained model (GCN_SPEC.md) with its PyTorch weights NAME_weights.pt next to it.
--fixture DIR: instead, a seeded random model of the shipped configuration written to DIR (the
speed does not depend on the weight values; no accuracy tables then).

Every case: `avm infer --ct ct.nii.gz --timings` in a fresh process (localiser -> crop -> CNN ->
graph blocks; total_s includes reading the template, model and CT and writing the mesh), its peak
memory (VmHWM, which avm reports in --timings: wait4's ru_maxrss would include this Python
process's own size, inherited through fork/exec) and CPU time (wait4); then PyTorch runs the same weights on the crop C used (--save-crop, a
second process), best of --torch-repeats with 1 thread, and also with 2 threads (as OpenCV) on
the first --two-thread-cases cases (on a loaded machine 2 threads are much slower and cost the
other users CPU); PyTorch's time is its better thread count; CNN and graph blocks timed apart.
C's network time is measured twice: cold, once in that fresh process (unet_s: what a user waits
for), and warm, best of --torch-repeats calls of avm_infer_nodes_from_crop on the same crop through
ctypes on libavm_logic (model loaded once), interleaved with the PyTorch runs so both see the same
machine load. The warm-vs-warm ratio is the like-for-like comparison; on the first
--cold-cases cases PyTorch's cold first call is also timed (a fresh Python process per case: the
first forward after building the model, imports and weight loading not counted) for cold vs cold.
"""
import ctypes
import argparse, json, os, platform, statistics, subprocess, sys, tempfile, time
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..")
sys.path.insert(0, os.path.join(ROOT, "Resources", "Training"))
import avm_net_common as C  # noqa: E402

REGIONS = ["leaflet0", "leaflet1", "leaflet2", "wall", "whole"]
LANDMARKS = ["H0", "H1", "H2", "C01", "C12", "C20"]


def run_cpu(cmd):
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _, status, ru = os.wait4(p.pid, 0)
    out, err = p.stdout.read(), p.stderr.read()
    return (status >> 8), out, err, ru.ru_utime + ru.ru_stime


def ms(v):
    return "%.3f" % statistics.mean(v), "%.3f" % (statistics.stdev(v) if len(v) > 1 else 0.0)


def template_graph(avm, tmp):
    t = os.path.join(tmp, "template.vtk")
    subprocess.run([avm, "template", "--out", t], check=True, capture_output=True)
    return C.read_vtk_points(t), C.read_vtk_quads(t)


class CInfer:
    """The C library's public API through ctypes: one loaded model, nodes from a given crop."""

    def __init__(self, avm, model, template):
        lib = ctypes.CDLL(os.path.join(os.path.dirname(os.path.abspath(avm)), "..", "lib", "libavm_logic.so"))
        lib.avm_context_create.restype = ctypes.c_void_p
        lib.avm_context_message.restype = ctypes.c_char_p
        lib.avm_context_message.argtypes = [ctypes.c_void_p]
        lib.avm_quadmesh_read.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.POINTER(ctypes.c_void_p)]
        lib.avm_quadmesh_point_count.argtypes = [ctypes.c_void_p]
        lib.avm_quadmesh_point_count.restype = ctypes.c_size_t
        lib.avm_infer_model_load.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_void_p,
                                             ctypes.POINTER(ctypes.c_void_p)]
        lib.avm_infer_nodes_from_crop.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                                                  ctypes.c_void_p]
        self.lib, self.ctx = lib, ctypes.c_void_p(lib.avm_context_create())
        self.templ, self.model = ctypes.c_void_p(), ctypes.c_void_p()
        if lib.avm_quadmesh_read(self.ctx, template.encode(), ctypes.byref(self.templ)) or \
                lib.avm_infer_model_load(self.ctx, model.encode(), self.templ, ctypes.byref(self.model)):
            raise RuntimeError(lib.avm_context_message(self.ctx).decode())
        self.n = lib.avm_quadmesh_point_count(self.templ)

    def nodes(self, crop, centre):
        x = np.ascontiguousarray(crop, dtype=np.float32)
        c = np.ascontiguousarray(centre, dtype=np.float64)
        out = np.zeros((self.n, 3))
        if self.lib.avm_infer_nodes_from_crop(self.ctx, self.model, x.ctypes.data, c.ctypes.data, out.ctypes.data):
            raise RuntimeError(self.lib.avm_context_message(self.ctx).decode())
        return out


def make_fixture(G, N, onnx_export, d, edges, pts, n_quads):
    """Seeded random UNet-GCN (shipped configuration) + localiser exported to d; returns (model path, net)."""
    import torch
    torch.manual_seed(1)
    net = G.UNetGCN(edges, pts.shape[0], size=C.CROP).eval()
    u0 = ((pts - pts.mean(0)) / C.HALF * 0.8).astype(np.float32)
    os.makedirs(d, exist_ok=True)
    G.export_model(net, u0, n_quads, d, "bench_unetgcn", "bench_unetgcn_nodes.bin", localiser="bench_loc.onnx")
    onnx_export.export(N.Localiser(base=8).eval(), (1, 1, C.LOC, C.LOC, C.LOC), os.path.join(d, "bench_loc.onnx"),
                       "ct_small", "heat")
    return os.path.join(d, "bench_unetgcn.onnx"), net


def torch_cold_worker(argv):
    """--cold-worker MODEL CROP THREADS [--fixture-seed]: one fresh-process first call, as JSON."""
    import torch
    import avm_gcn as G
    model, crop, threads = argv[0], argv[1], int(argv[2])
    torch.set_num_threads(threads)
    tmp = tempfile.mkdtemp(prefix="avm_bench_cold_")
    pts, quads = template_graph(argv[3], tmp)
    edges = C.neighbour_edges(quads)
    w = torch.load(model[:-5] + "_weights.pt")
    cfg = w["config"]
    net = G.UNetGCN(edges, pts.shape[0], size=cfg["crop"], base=cfg["base"], hidden=cfg["hidden"],
                    residual=cfg["residual"], disp_scale=cfg["disp_scale"]).eval()
    net.load_state_dict(w["net"])
    meta = json.load(open(model[:-5] + ".json"))
    u0 = torch.from_numpy(np.fromfile(os.path.join(os.path.dirname(model), meta["nodes_file"]), dtype="<f4").reshape(-1, 3))
    x = torch.from_numpy(np.fromfile(crop, dtype="<f4").reshape(1, 1, C.CROP, C.CROP, C.CROP))
    with torch.no_grad():
        t0 = time.perf_counter()
        net.deform(net.unet(x), u0)
        print(json.dumps({"first_s": time.perf_counter() - t0}))


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--cold-worker":
        return torch_cold_worker(sys.argv[2:])
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--avm", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--model", default=os.path.join(ROOT, "Resources", "Models", "avm_unetgcn_quad.onnx"))
    ap.add_argument("--fixture", default="", help="write and benchmark a seeded random model in this folder")
    ap.add_argument("--out", default=os.path.join(HERE, "results", "unetgcn.md"))
    ap.add_argument("--split", default="test")
    ap.add_argument("--torch-repeats", type=int, default=3)
    ap.add_argument("--two-thread-cases", type=int, default=3)
    ap.add_argument("--cold-cases", type=int, default=4, help="PyTorch cold first call on this many cases "
                    "(trained models only: it needs NAME_weights.pt)")
    ap.add_argument("--limit", type=int, default=0, help="development: first N cases only")
    a = ap.parse_args()
    import torch
    import avm_gcn as G
    import avm_nets as N
    import onnx_export
    load_start = os.getloadavg()
    tmp = tempfile.mkdtemp(prefix="avm_bench_unetgcn_")
    pts, quads = template_graph(a.avm, tmp)
    edges = C.neighbour_edges(quads)
    if a.fixture:
        a.model, net = make_fixture(G, N, onnx_export, a.fixture, edges, pts, quads.shape[0])
    else:
        w = torch.load(a.model[:-5] + "_weights.pt")
        cfg = w["config"]
        net = G.UNetGCN(edges, pts.shape[0], size=cfg["crop"], base=cfg["base"], hidden=cfg["hidden"],
                        residual=cfg["residual"], disp_scale=cfg["disp_scale"]).eval()
        net.load_state_dict(w["net"])
    meta = json.load(open(a.model[:-5] + ".json"))
    u0 = torch.from_numpy(np.fromfile(os.path.join(os.path.dirname(a.model), meta["nodes_file"]),
                                      dtype="<f4").reshape(-1, 3))
    cinf = CInfer(a.avm, a.model, os.path.join(ROOT, "Resources", "Templates", "avm_template_default.vtp"))
    cohort = os.path.join(a.work, "cohort")
    cases = sorted(c for c in os.listdir(cohort) if c.startswith("case_") and
                   json.load(open(os.path.join(cohort, c, "truth.json")))["split"] == a.split)
    if a.limit:
        cases = cases[:a.limit]
    rows, totals, rss, cpus, c_net, t_net, t_cnn, t_gcn, node_diff, t_thr, c_warm = [], [], [], [], [], [], [], [], [], [], []
    t_cold, c_cold_same = [], []
    for case in cases:
        ct = os.path.join(cohort, case, "ct.nii.gz")
        pred = os.path.join(tmp, case + ".vtk")
        crop = os.path.join(tmp, case + ".crop")
        code, out, err, cpu = run_cpu([a.avm, "infer", "--ct", ct, "--model", a.model, "--out", pred, "--timings"])
        if code != 0:
            print(case, "infer failed:", err.strip()); continue
        tm = json.loads(out.strip().splitlines()[-1])
        peak = tm["peak_rss_mb"]
        totals.append(tm["total_s"]); rss.append(peak); cpus.append(cpu); c_net.append(tm["unet_s"])
        subprocess.run([a.avm, "infer", "--ct", ct, "--model", a.model, "--out", os.path.join(tmp, "x.vtk"),
                        "--save-crop", crop], check=True, capture_output=True)
        x = torch.from_numpy(np.fromfile(crop, dtype="<f4").reshape(1, 1, C.CROP, C.CROP, C.CROP))
        centre = np.array(json.load(open(crop + ".json"))["centre_lps_mm"])
        best, best_cnn, best_gcn = 1e9, 1e9, 1e9
        by_threads = {}
        c_best = 1e9
        with torch.no_grad():
            for _ in range(a.torch_repeats):
                t0 = time.perf_counter()
                cinf.nodes(x.numpy(), centre)
                c_best = min(c_best, time.perf_counter() - t0)
            for threads in ((1, 2) if len(t_thr) < a.two_thread_cases else (1,)):
                torch.set_num_threads(threads)
                bt = 1e9
                for _ in range(a.torch_repeats):
                    t0 = time.perf_counter()
                    f = net.unet(x)
                    t1 = time.perf_counter()
                    u = net.deform(f, u0)[-1]
                    t2 = time.perf_counter()
                    bt = min(bt, t2 - t0)
                    if t2 - t0 < best:
                        best, best_cnn, best_gcn = t2 - t0, t1 - t0, t2 - t1
                by_threads[threads] = bt
        t_net.append(best); t_cnn.append(best_cnn); t_gcn.append(best_gcn)
        t_thr.append(by_threads)
        c_warm.append(c_best)
        if not a.fixture and len(t_cold) < a.cold_cases:
            r = subprocess.run([sys.executable, os.path.abspath(__file__), "--cold-worker", a.model, crop, "1", a.avm],
                               check=True, capture_output=True, text=True)
            t_cold.append(json.loads(r.stdout.strip().splitlines()[-1])["first_s"])
            c_cold_same.append(tm["unet_s"])
        node_diff.append(float(np.linalg.norm(C.crop_norm_to_lps(u[0].double().numpy(), centre) -
                                              C.read_vtk_points(pred), axis=1).max()))
        line = ("%s total %.3f s  network C cold %.3f s, warm %.3f s / torch %.3f s (cnn %.3f + gcn %.3f)  "
                "C-torch %.1e mm  rss %.0f MB" % (case, tm["total_s"], tm["unet_s"], c_best, best, best_cnn, best_gcn,
                                                  node_diff[-1], peak))
        if not a.fixture:
            ev = os.path.join(tmp, case + ".json")
            subprocess.run([a.avm, "evaluate", "--mesh", pred, "--reference", os.path.join(a.work, "gt", case + ".vtk"),
                            "--json", ev, "--quiet"], check=True, capture_output=True)
            rows.append(json.load(open(ev)))
            line += "  APPD whole %.3f mm" % rows[-1]["regions"]["whole"]["appd"]
        print(line, flush=True)
    what = ("seeded random fixture of the shipped configuration (--fixture; speed only)" if a.fixture
            else os.path.relpath(a.model, ROOT))
    L = ["# UNet-GCN benchmark (%s split)\n" % a.split,
         "Run %s UTC on %s (%s, %d cores), avm = %s, model = %s. Cases: %d of %d. Written by "
         "Testing/Benchmarks/bench_unetgcn.py.\n" % (time.strftime("%Y-%m-%d %H:%M", time.gmtime()), platform.node(),
                                                     platform.machine(), os.cpu_count(), a.avm, what, len(totals),
                                                     len(cases)),
         "Load average at the start: %s; at the end: %s (the machine was shared with other engineers' builds, "
         "tests and a network training in the background).\n"
         % (", ".join("%.1f" % v for v in load_start), ", ".join("%.1f" % v for v in os.getloadavg()))]
    if rows:
        L += ["## Table 1 layout: surface accuracy (mm), mean and std over the test cases\n",
              "| Region | metric | mean | std |", "|---|---|---|---|"]
        for r in REGIONS:
            for key, name in (("appd", "APPD"), ("chamfer", "Chamfer"), ("hausdorff", "HD")):
                m, s = ms([j["regions"][r][key] for j in rows])
                L.append("| %s | %s | %s | %s |" % (r, name, m, s))
        L += ["\n## Table 2 layout: landmark errors (mm)\n", "| Landmark | mean | std |", "|---|---|---|"]
        for lm in LANDMARKS:
            m, s = ms([j["landmarks"][lm]["error"] for j in rows])
            L.append("| Landmark-%s | %s | %s |" % (lm, m, s))
        L.append("")
    L += ["## Speed and memory\n",
          "- CT to mesh (`avm infer`, a fresh process per case, incl. reading template, model and CT and writing "
          "the mesh): median %.3f s, min %.3f, max %.3f (target <= 1.5 s); CPU time (user + sys) of the process: "
          "median %.3f s.\n" % (statistics.median(totals), min(totals), max(totals), statistics.median(cpus)),
          "- Network part (CNN + 3 graph blocks + mapping to LPS), same weights and crop: C (OpenCV dnn + C) warm "
          "median %.4f s (best of %d in-process calls), cold median %.4f s (the one call of a fresh `avm infer`); "
          "PyTorch warm median %.4f s (best of %d runs at its better thread count; CNN %.4f + graph blocks %.4f; "
          "1 thread: median %.4f s over all cases; 2 threads: median %.4f s over the first %d cases). "
          "PyTorch / C: %.2fx warm vs warm, %.2fx PyTorch warm vs C cold.\n"
          % (statistics.median(c_warm), a.torch_repeats, statistics.median(c_net), statistics.median(t_net),
             a.torch_repeats, statistics.median(t_cnn), statistics.median(t_gcn),
             statistics.median([t[1] for t in t_thr]), statistics.median([t[2] for t in t_thr if 2 in t] or [0]),
             len([t for t in t_thr if 2 in t]),
             statistics.median(t_net) / statistics.median(c_warm), statistics.median(t_net) / statistics.median(c_net)),
          ("- Cold vs cold on the first %d cases: C (fresh `avm infer`) median %.4f s, PyTorch (fresh process, "
           "1 thread, first forward after loading) median %.4f s: PyTorch / C = %.2fx.\n"
           % (len(t_cold), statistics.median(c_cold_same), statistics.median(t_cold),
              statistics.median(t_cold) / statistics.median(c_cold_same)) if t_cold else
           "- Cold vs cold: not measured (a fixture has no PyTorch weights file).\n"),
          "- Nodes C vs PyTorch on the same crop: max difference %.2e mm over all cases.\n" % max(node_diff),
          "- Peak resident memory of `avm infer` (VmHWM): median %.0f MB, max %.0f MB.\n" % (statistics.median(rss), max(rss))]
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    with open(a.out, "w") as f:
        f.write("\n".join(L) + "\n")
    print("\n".join(L))


if __name__ == "__main__":
    main()
