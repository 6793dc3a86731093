#!/usr/bin/python3
"""UNet-GCN benchmark: CT-to-mesh time of `avm infer` (C: OpenCV dnn CNN + C graph convolutions),
the network step C vs PyTorch on the same weights and input, C-vs-PyTorch node agreement, peak
memory, and (trained models) accuracy in the paper's Tables 1-2 layout.

  /usr/bin/python3 Testing/Benchmarks/bench_unetgcn.py --avm build/bin/avm --work WORK \
      [--model Resources/Models/avm_unetgcn_quad.onnx | --fixture DIR] [--out results/unetgcn.md]

WORK holds cohort/ (case_*/ct.nii.gz, truth.json with the split) and gt/ (fitted ground truth).
--model: a trained model (GCN_SPEC.md) with its PyTorch weights NAME_weights.pt next to it.
--fixture DIR: instead, a seeded random model of the shipped configuration written to DIR (the
speed does not depend on the weight values; no accuracy tables then).

Every case: `avm infer --ct ct.nii.gz --timings` in a fresh process (localiser -> crop -> CNN ->
graph blocks; total_s includes reading the template, model and CT and writing the mesh), its peak
memory (VmHWM, which avm reports in --timings: wait4's ru_maxrss would include this Python
process's own size, inherited through fork/exec) and CPU time (wait4); a second `avm infer
--save-crop` gives the crop both implementations then run. The network step is timed as defined
below (time_network_step, shared with evaluate_models.py's speed section):

  network step  the crop (S^3 float32, in memory) -> the N x 3 nodes. C: avm_infer_nodes_from_crop
                through ctypes on libavm_logic (OpenCV dnn CNN, C graph blocks, mapping to LPS);
                PyTorch: net.unet(crop) then net.deform (CNN, graph blocks) under torch.no_grad, the
                same weights. Neither includes loading, the CT or the crop.
  threads       C: avm_infer_set_threads(n), i.e. cv::setNumThreads(n) for OpenCV's pool (TBB in
                Debian's OpenCV) which also runs the graph blocks' row tasks; PyTorch:
                torch.set_num_threads(n) (OpenMP). Each is measured at 1 and at 2 threads (the
                machine has 2 cores); "best" is each one's faster thread count.
  warm          the model loaded once in this process; per configuration one untimed call after
                switching the thread count, then --repeats timed calls; per case the median of
                those, then the median over the cases. The configurations run back to back per case
                (C 1 thread, PyTorch 1 thread, C 2 threads, and PyTorch 2 threads on the first
                --two-thread-cases cases: on a loaded machine its OpenMP threads spin), in an order
                rotated from case to case, so a change in the machine's load hits all of them alike.
  cold          the first call after loading the model, in a fresh process (C: a Python worker
                loading libavm_logic through ctypes; PyTorch: a worker building the net and loading
                the weights; imports and loading not timed), on the first --cold-cases cases, at 1
                and 2 threads each; and `avm infer`'s own unet_s (the CLI's one call, default
                threads) on every case.
"""
import ctypes
import argparse, json, os, platform, re, statistics, subprocess, sys, tempfile, time
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..")
sys.path.insert(0, os.path.join(ROOT, "Resources", "Training"))
import avm_net_common as C  # noqa: E402
from bench_common import accuracy_tables, run_waited  # noqa: E402
TEMPLATE = os.path.join(ROOT, "Resources", "Templates", "avm_template_default.vtp")


def template_graph(avm, tmp):
    t = os.path.join(tmp, "template.vtk")
    subprocess.run([avm, "template", "--out", t], check=True, capture_output=True)
    return C.read_vtk_points(t), C.read_vtk_quads(t)


class CInfer:
    """The C library's public API through ctypes: one loaded model, nodes from a given crop."""

    def __init__(self, avm, model, template=TEMPLATE):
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
        lib.avm_infer_set_threads.argtypes = [ctypes.c_int]
        lib.avm_infer_last_step_times.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double),
                                                  ctypes.POINTER(ctypes.c_double)]
        self.lib, self.ctx = lib, ctypes.c_void_p(lib.avm_context_create())
        self.templ, self.model = ctypes.c_void_p(), ctypes.c_void_p()
        if lib.avm_quadmesh_read(self.ctx, template.encode(), ctypes.byref(self.templ)) or \
                lib.avm_infer_model_load(self.ctx, model.encode(), self.templ, ctypes.byref(self.model)):
            raise RuntimeError(lib.avm_context_message(self.ctx).decode())
        self.n = lib.avm_quadmesh_point_count(self.templ)

    def set_threads(self, n):
        self.lib.avm_infer_set_threads(n)

    def nodes(self, crop, centre):
        x = np.ascontiguousarray(crop, dtype=np.float32)
        c = np.ascontiguousarray(centre, dtype=np.float64)
        out = np.zeros((self.n, 3))
        if self.lib.avm_infer_nodes_from_crop(self.ctx, self.model, x.ctypes.data, c.ctypes.data, out.ctypes.data):
            raise RuntimeError(self.lib.avm_context_message(self.ctx).decode())
        return out

    def last_split(self):
        a, b = ctypes.c_double(), ctypes.c_double()
        self.lib.avm_infer_last_step_times(self.model, ctypes.byref(a), ctypes.byref(b))
        return a.value, b.value


def time_network_step(cinf, net, u0, crop, centre, configs, repeats):
    """Warm network-step times on one crop (see the module docstring). configs: [("c"|"torch", threads)]
    in the order to run. Returns ({config: dict(t=[s], cnn=[s], rest=[s])}, C nodes (LPS), PyTorch u)."""
    import torch
    x = torch.from_numpy(np.ascontiguousarray(crop, dtype=np.float32).reshape(1, 1, *([round(crop.size ** (1 / 3))] * 3)))
    res, c_nodes, t_u = {}, None, None
    for impl, threads in configs:
        r = res.setdefault((impl, threads), dict(t=[], cnn=[], rest=[]))
        if impl == "c":
            cinf.set_threads(threads)
            c_nodes = cinf.nodes(crop, centre)  # untimed: the first call at this thread count
            for _ in range(repeats):
                t0 = time.perf_counter()
                cinf.nodes(crop, centre)
                r["t"].append(time.perf_counter() - t0)
                cnn, rest = cinf.last_split()
                r["cnn"].append(cnn); r["rest"].append(rest)
        else:
            torch.set_num_threads(threads)
            with torch.no_grad():
                t_u = net.deform(net.unet(x), u0)[-1]
                for _ in range(repeats):
                    t0 = time.perf_counter()
                    f = net.unet(x)
                    t1 = time.perf_counter()
                    net.deform(f, u0)
                    t2 = time.perf_counter()
                    r["t"].append(t2 - t0); r["cnn"].append(t1 - t0); r["rest"].append(t2 - t1)
    cinf.set_threads(0)
    torch.set_num_threads(1)
    return res, c_nodes, t_u


def rotated(configs, k):
    k %= len(configs)
    return configs[k:] + configs[:k]


def thread_settings():
    """One line naming OpenCV's and torch's versions and parallel backends, for the results."""
    import torch
    info = torch.__config__.parallel_info()
    backend = re.search(r"ATen parallel backend: (\S+)", info)
    interop = re.search(r"at::get_num_interop_threads\(\) : (\d+)", info)
    return ("torch %s (parallel backend %s, interop threads %s, torch.set_num_threads as stated)"
            % (torch.__version__, backend.group(1) if backend else "?", interop.group(1) if interop else "?"))


def opencv_settings(avm):
    lib = os.path.join(os.path.dirname(os.path.abspath(avm)), "..", "lib", "libavm_logic.so")
    r = subprocess.run(["ldd", lib], capture_output=True, text=True).stdout
    dnn = re.search(r"libopencv_dnn\.so\.(\S+) => (\S+)", r)
    tbb = re.search(r"(libtbb\.so\S*) =>", r)
    ver = ""
    if dnn:
        real = os.path.realpath(dnn.group(2))
        m = re.search(r"\.so\.([\d.]+)$", real)
        ver = m.group(1) if m else dnn.group(1)
    return ("OpenCV %s dnn (DNN_BACKEND_OPENCV, DNN_TARGET_CPU; thread pool %s; cv::setNumThreads as stated, "
            "default 2 in avm)" % (ver or "?", "TBB (" + tbb.group(1) + ")" if tbb else "not TBB"))


def cold_worker(argv):
    """--cold-worker c|torch MODEL CROP THREADS AVM: one fresh-process first call, as JSON."""
    impl, model, crop_path, threads, avm = argv[0], argv[1], argv[2], int(argv[3]), argv[4]
    crop = np.fromfile(crop_path, dtype="<f4")
    centre = np.array(json.load(open(crop_path + ".json"))["centre_lps_mm"])
    if impl == "c":
        cinf = CInfer(avm, model)
        cinf.set_threads(threads)
        t0 = time.perf_counter()
        cinf.nodes(crop, centre)
        print(json.dumps({"first_s": time.perf_counter() - t0}))
        return
    import torch
    import avm_gcn as G
    torch.set_num_threads(threads)
    tmp = tempfile.mkdtemp(prefix="avm_bench_cold_")
    pts, quads = template_graph(avm, tmp)
    net, u0 = load_torch(G, model, pts, quads)
    x = torch.from_numpy(crop.reshape(1, 1, C.CROP, C.CROP, C.CROP))
    with torch.no_grad():
        t0 = time.perf_counter()
        net.deform(net.unet(x), u0)
        print(json.dumps({"first_s": time.perf_counter() - t0}))


def load_torch(G, model, pts, quads):
    import torch
    w = torch.load(model[:-5] + "_weights.pt")
    cfg = w["config"]
    net = G.UNetGCN(C.neighbour_edges(quads), pts.shape[0], size=cfg["crop"], base=cfg["base"], hidden=cfg["hidden"],
                    residual=cfg["residual"], disp_scale=cfg["disp_scale"]).eval()
    net.load_state_dict(w["net"])
    meta = json.load(open(model[:-5] + ".json"))
    u0 = torch.from_numpy(np.fromfile(os.path.join(os.path.dirname(model), meta["nodes_file"]), dtype="<f4").reshape(-1, 3))
    return net, u0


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


CONFIG_NAMES = {("c", 1): "C, 1 thread", ("torch", 1): "PyTorch, 1 thread", ("c", 2): "C, 2 threads",
                ("torch", 2): "PyTorch, 2 threads"}


def med(v):
    return statistics.median(v) if v else float("nan")


def speed_lines(warm, cold, c_cli, two_cases, repeats):
    """The network-step part of the results (warm: list per case of time_network_step dicts)."""
    L = ["- Network step (crop in memory -> nodes; definitions in the script's docstring), warm: per case the "
         "median of %d calls after one untimed call, then the median over the cases (in brackets the fastest "
         "per-case median); CNN = the OpenCV dnn / torch CNN forward, rest = graph blocks (C: and the mapping "
         "to LPS):\n" % repeats,
         "| implementation | threads | cases | warm median s | (fastest case) | CNN s | rest s |",
         "|---|---|---|---|---|---|---|"]
    per = {}
    for cfg in (("c", 1), ("torch", 1), ("c", 2), ("torch", 2)):
        rows = [w[cfg] for w in warm if cfg in w]
        if not rows:
            continue
        t = [med(r["t"]) for r in rows]
        per[cfg] = t
        L.append("| %s | %d | %d | %.4f | (%.4f) | %.4f | %.4f |" % (
            "C (OpenCV dnn + C)" if cfg[0] == "c" else "PyTorch", cfg[1], len(rows), med(t), min(t),
            med([med(r["cnn"]) for r in rows]), med([med(r["rest"]) for r in rows])))
    L.append("")
    c1, t1 = per.get(("c", 1)), per.get(("torch", 1))
    if c1 and t1:
        L.append("- Warm, 1 thread each, all %d cases: PyTorch / C = %.2fx (per-case ratios: median %.2fx, min %.2fx)."
                 % (len(c1), med(t1) / med(c1), med([b / a for a, b in zip(c1, t1)]),
                    min(b / a for a, b in zip(c1, t1))))
    if all(k in per for k in (("c", 1), ("torch", 1), ("c", 2), ("torch", 2))):
        k = two_cases
        sub = {cfg: per[cfg][:k] for cfg in per}
        bc = min((1, 2), key=lambda n: med(sub[("c", n)]))
        bt = min((1, 2), key=lambda n: med(sub[("torch", n)]))
        L.append("- Warm, each at its best thread count on the first %d cases (all four configurations measured): "
                 "C at %d thread(s) %.4f s, PyTorch at %d thread(s) %.4f s: PyTorch / C = %.2fx (C 1/2 threads "
                 "%.4f / %.4f s, PyTorch 1/2 threads %.4f / %.4f s on these cases)."
                 % (len(sub[("torch", 2)]), bc, med(sub[("c", bc)]), bt, med(sub[("torch", bt)]),
                    med(sub[("torch", bt)]) / med(sub[("c", bc)]), med(sub[("c", 1)]), med(sub[("c", 2)]),
                    med(sub[("torch", 1)]), med(sub[("torch", 2)])))
    if cold:
        L.append("- Cold (the first call after loading, a fresh process per measurement, first %d cases), median: %s."
                 % (len(cold), "; ".join("%s %.4f s" % (CONFIG_NAMES[cfg], med([c[cfg] for c in cold if cfg in c]))
                                         for cfg in (("c", 1), ("torch", 1), ("c", 2), ("torch", 2))
                                         if any(cfg in c for c in cold))))
        c1c = [c[("c", 1)] for c in cold if ("c", 1) in c and ("torch", 1) in c]
        t1c = [c[("torch", 1)] for c in cold if ("c", 1) in c and ("torch", 1) in c]
        if c1c:
            L.append("  Cold, 1 thread each: PyTorch / C = %.2fx." % (med(t1c) / med(c1c)))
    L.append("- `avm infer`'s own network step (unet_s: its one, cold call, default 2 OpenCV threads) on all cases: "
             "median %.4f s, min %.4f, max %.4f.\n" % (med(c_cli), min(c_cli), max(c_cli)))
    return L


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--cold-worker":
        return cold_worker(sys.argv[2:])
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--avm", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--model", default=os.path.join(ROOT, "Resources", "Models", "avm_unetgcn_quad.onnx"))
    ap.add_argument("--fixture", default="", help="write and benchmark a seeded random model in this folder")
    ap.add_argument("--out", default=os.path.join(HERE, "results", "unetgcn.md"))
    ap.add_argument("--split", default="test")
    ap.add_argument("--repeats", "--torch-repeats", type=int, default=5, help="timed warm calls per configuration and case")
    ap.add_argument("--two-thread-cases", type=int, default=6, help="PyTorch at 2 threads on this many cases")
    ap.add_argument("--cold-cases", type=int, default=4, help="cold first calls (fresh processes) on this many cases "
                    "(PyTorch: trained models only, it needs NAME_weights.pt)")
    ap.add_argument("--limit", type=int, default=0, help="development: first N cases only")
    a = ap.parse_args()
    import torch
    import avm_gcn as G
    import avm_nets as N
    import onnx_export
    torch.set_num_threads(1)
    load_start, t_start = os.getloadavg(), time.time()
    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip() or "?"
    dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--untracked-files=no", "Logic"],
                           capture_output=True, text=True).stdout.strip()
    net_commit = subprocess.run(["git", "-C", ROOT, "log", "-1", "--format=%h", "--", "Logic/src/infer/avm_gcn.c",
                                 "Logic/src/infer/avm_infer.c", "Logic/src/infer/avm_infer_dnn.cxx"],
                                capture_output=True, text=True).stdout.strip() or "?"
    lib_path = os.path.join(os.path.dirname(os.path.abspath(a.avm)), "..", "lib", "libavm_logic.so")
    lib_built = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(os.path.getmtime(os.path.realpath(lib_path))))
    tmp = tempfile.mkdtemp(prefix="avm_bench_unetgcn_")
    pts, quads = template_graph(a.avm, tmp)
    edges = C.neighbour_edges(quads)
    if a.fixture:
        a.model, net = make_fixture(G, N, onnx_export, a.fixture, edges, pts, quads.shape[0])
        meta = json.load(open(a.model[:-5] + ".json"))
        u0 = torch.from_numpy(np.fromfile(os.path.join(os.path.dirname(a.model), meta["nodes_file"]),
                                          dtype="<f4").reshape(-1, 3))
    else:
        net, u0 = load_torch(G, a.model, pts, quads)
    cinf = CInfer(a.avm, a.model)
    cohort = os.path.join(a.work, "cohort")
    cases = sorted(c for c in os.listdir(cohort) if c.startswith("case_") and
                   json.load(open(os.path.join(cohort, c, "truth.json")))["split"] == a.split)
    if a.limit:
        cases = cases[:a.limit]
    rows, totals, rss, cpus, c_cli, node_diff, warm, cold, loads = [], [], [], [], [], [], [], [], []
    for ci, case in enumerate(cases):
        ct = os.path.join(cohort, case, "ct.nii.gz")
        pred = os.path.join(tmp, case + ".vtk")
        crop_path = os.path.join(tmp, case + ".crop")
        code, out, err, _, cpu = run_waited([a.avm, "infer", "--ct", ct, "--model", a.model, "--out", pred, "--timings"])
        if code != 0:
            print(case, "infer failed:", err.strip()); continue
        tm = json.loads(out.strip().splitlines()[-1])
        totals.append(tm["total_s"]); rss.append(tm["peak_rss_mb"]); cpus.append(cpu); c_cli.append(tm["unet_s"])
        subprocess.run([a.avm, "infer", "--ct", ct, "--model", a.model, "--out", os.path.join(tmp, "x.vtk"),
                        "--save-crop", crop_path], check=True, capture_output=True)
        crop = np.fromfile(crop_path, dtype="<f4")
        centre = np.array(json.load(open(crop_path + ".json"))["centre_lps_mm"])
        configs = [("c", 1), ("torch", 1), ("c", 2)] + ([("torch", 2)] if ci < a.two_thread_cases else [])
        w, c_nodes, t_u = time_network_step(cinf, net, u0, crop, centre, rotated(configs, ci), a.repeats)
        warm.append(w)
        loads.append(os.getloadavg()[0])
        if ci < a.cold_cases:
            cd = {}
            for impl, threads in rotated([("c", 1), ("torch", 1), ("c", 2), ("torch", 2)], ci):
                if impl == "torch" and a.fixture:
                    continue
                r = subprocess.run([sys.executable, os.path.abspath(__file__), "--cold-worker", impl, a.model, crop_path,
                                    str(threads), a.avm], check=True, capture_output=True, text=True)
                cd[(impl, threads)] = json.loads(r.stdout.strip().splitlines()[-1])["first_s"]
            cold.append(cd)
        t_lps = C.crop_norm_to_lps(t_u[0].double().numpy(), centre)
        node_diff.append(float(max(np.linalg.norm(t_lps - C.read_vtk_points(pred), axis=1).max(),
                                   np.linalg.norm(t_lps - c_nodes, axis=1).max())))
        line = ("%s total %.3f s  network warm C1 %.3f / torch1 %.3f / C2 %.3f s%s, avm infer's %.3f s  "
                "C-torch %.1e mm  rss %.0f MB  load %.1f" % (
                    case, tm["total_s"], med(w[("c", 1)]["t"]), med(w[("torch", 1)]["t"]), med(w[("c", 2)]["t"]),
                    " / torch2 %.3f" % med(w[("torch", 2)]["t"]) if ("torch", 2) in w else "", tm["unet_s"],
                    node_diff[-1], tm["peak_rss_mb"], loads[-1]))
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
         "Run %s UTC (%.0f min) on %s (%s, %d cores, %s), avm = %s (libavm_logic.so built %s; repository at "
         "commit %s%s when the run started; the network code last changed in commit %s), model = %s. "
         "Cases: %d of %d. Written by `Testing/Benchmarks/bench_unetgcn.py`.\n"
         % (time.strftime("%Y-%m-%d %H:%M", time.gmtime(t_start)), (time.time() - t_start) / 60, platform.node(),
            platform.machine(), os.cpu_count(), cpu_model(), a.avm, lib_built, commit,
            " with uncommitted changes under Logic/" if dirty else "", net_commit, what, len(totals), len(cases)),
         "Load average at the start: %s; at the end: %s; 1-minute load after each case: median %.1f, min %.1f, "
         "max %.1f (the machine was shared with other engineers' work and network trainings; every "
         "comparison below ran interleaved in the same run, so the load hits C and PyTorch alike).\n"
         % (", ".join("%.1f" % v for v in load_start), ", ".join("%.1f" % v for v in os.getloadavg()),
            med(loads), min(loads), max(loads)),
         "Thread settings: %s; %s. `avm infer` itself runs with its default (2 OpenCV threads).\n"
         % (opencv_settings(a.avm), thread_settings())]
    if rows:
        L += accuracy_tables(rows)
        L.append("")
    L += ["## Speed and memory\n",
          "- CT to mesh (`avm infer`, a fresh process per case, incl. reading template, model and CT and writing "
          "the mesh): median %.3f s, min %.3f, max %.3f (target <= 1.5 s); CPU time (user + sys) of the process: "
          "median %.3f s.\n" % (statistics.median(totals), min(totals), max(totals), statistics.median(cpus))]
    L += speed_lines(warm, cold, c_cli, a.two_thread_cases, a.repeats)
    L += ["- Nodes C vs PyTorch on the same crop: max difference %.2e mm over all cases.\n" % max(node_diff),
          "- Peak resident memory of `avm infer` (VmHWM): median %.0f MB, max %.0f MB.\n" % (statistics.median(rss), max(rss))]
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    with open(a.out, "w") as f:
        f.write("\n".join(L) + "\n")
    print("\n".join(L))


def cpu_model():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "?"


if __name__ == "__main__":
    main()
