#!/usr/bin/python3
"""UNet-Disp benchmark on the test split: accuracy (paper Tables 1-2 layout), CT-to-mesh time,
network part C/OpenCV vs PyTorch on the same weights and input, peak memory.

  /usr/bin/python3 Testing/Benchmarks/bench_unetdisp.py --avm build-net/bin/avm --work WORK \
      [--model Resources/Models/avm_unetdisp.onnx] [--out Testing/Benchmarks/results/unetdisp.md]

WORK is prepare_data.py's work dir (cohort/ with the CTs, gt/ with the fitted ground truth).
Every test case: `avm infer --ct ct.nii.gz --timings` (localiser -> crop -> UNet-Disp, a fresh
process: reading the template, model and CT included in total_s), its peak RSS (wait4), then
`avm evaluate --mesh pred --reference gt`. PyTorch runs the shipped weights
(avm_unetdisp_weights.pt) on the crop C fed to OpenCV (--save-crop), in this same run, with the
same thread count (2) as OpenCV.
"""
import argparse, json, os, platform, statistics, subprocess, sys, tempfile, time
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "Resources", "Training"))
import avm_net_common as C  # noqa: E402
from bench_common import accuracy_tables, run_waited  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--avm", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--model", default=os.path.join(HERE, "..", "..", "Resources", "Models", "avm_unetdisp.onnx"))
    ap.add_argument("--out", default=os.path.join(HERE, "results", "unetdisp.md"))
    ap.add_argument("--split", default="test")
    ap.add_argument("--torch-repeats", type=int, default=3)
    ap.add_argument("--limit", type=int, default=0, help="development: first N cases only")
    a = ap.parse_args()
    import torch
    import avm_nets as N
    torch.set_num_threads(2)
    wpath = a.model[:-5] + "_weights.pt"
    w = torch.load(wpath)
    unet = N.UNetDisp(size=C.CROP, base=w["config"]["base"], levels=w["config"]["levels"]).eval()
    unet.load_state_dict(w["unet"])
    cohort = os.path.join(a.work, "cohort")
    cases = sorted(c for c in os.listdir(cohort) if c.startswith("case_") and
                   json.load(open(os.path.join(cohort, c, "truth.json")))["split"] == a.split)
    if a.limit:
        cases = cases[:a.limit]
    tmp = tempfile.mkdtemp(prefix="avm_bench_unetdisp_")
    load_start = os.getloadavg()
    try:
        commit = subprocess.run(["git", "-C", os.path.join(HERE, "..", ".."), "rev-parse", "--short", "HEAD"],
                                capture_output=True, text=True, check=True).stdout.strip()
        if subprocess.run(["git", "-C", os.path.join(HERE, "..", ".."), "status", "--porcelain", "--",
                           "Resources/Models", "Logic"], capture_output=True, text=True).stdout.strip():
            commit += " (Resources/Models or Logic modified in the working tree)"
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    cpus, rows, totals, rss, c_unet, t_unet, node_diff, centre_err = [], [], [], [], [], [], [], []
    for case in cases:
        pred = os.path.join(tmp, case + ".vtk")
        crop = os.path.join(tmp, case + ".crop")
        code, out, err, peak, cpu = run_waited([a.avm, "infer", "--ct", os.path.join(cohort, case, "ct.nii.gz"),
                                                 "--model", a.model, "--out", pred, "--timings"])
        if code != 0:
            print(case, "infer failed:", err.strip()); continue
        tm = json.loads(out.strip().splitlines()[-1])
        totals.append(tm["total_s"]); rss.append(peak); cpus.append(cpu); c_unet.append(tm["unet_s"])
        # the crop C used, for PyTorch on the same input (a second process: --save-crop re-localises)
        subprocess.run([a.avm, "infer", "--ct", os.path.join(cohort, case, "ct.nii.gz"), "--model", a.model,
                        "--out", os.path.join(tmp, "x.vtk"), "--save-crop", crop], check=True, capture_output=True)
        x = torch.from_numpy(np.fromfile(crop, dtype="<f4").reshape(1, 1, C.CROP, C.CROP, C.CROP))
        centre = np.array(json.load(open(crop + ".json"))["centre_lps_mm"])
        nodes = torch.from_numpy(np.fromfile(a.model[:-5] + "_nodes.bin", dtype="<f4").reshape(-1, 3))[None]
        best = 1e9
        with torch.no_grad():
            for _ in range(a.torch_repeats):
                t0 = time.time()
                u = nodes + N.sample_nodes(unet(x), nodes)
                best = min(best, time.time() - t0)
        t_unet.append(best)
        node_diff.append(float(np.abs(C.crop_norm_to_lps(u[0].double().numpy(), centre) - C.read_vtk_points(pred)).max()))
        gtn = C.read_vtk_points(os.path.join(a.work, "gt", case + ".vtk"))
        centre_err.append(float(np.linalg.norm(centre - 0.5 * (gtn.min(0) + gtn.max(0)))))
        ev = os.path.join(tmp, case + ".json")
        subprocess.run([a.avm, "evaluate", "--mesh", pred, "--reference", os.path.join(a.work, "gt", case + ".vtk"),
                        "--json", ev, "--quiet"], check=True, capture_output=True)
        j = json.load(open(ev))
        rows.append(j)
        print("%s APPD whole %.3f mm  total %.3f s  unet C %.3f s / torch %.3f s  centre err %.2f mm  rss %.0f MB"
              % (case, j["regions"]["whole"]["appd"], tm["total_s"], tm["unet_s"], best, centre_err[-1], peak),
              flush=True)
    L = ["# UNet-Disp benchmark (%s split)\n" % a.split,
         "Run %s on %s (%s, %d cores), avm = %s, model = %s. Cases evaluated: %d of %d. Written by "
         "Testing/Benchmarks/bench_unetdisp.py.\n" % (time.strftime("%Y-%m-%d %H:%M"), platform.node(),
                                                      platform.machine(), os.cpu_count(), a.avm,
                                                      os.path.relpath(a.model, os.path.join(HERE, "..", "..")),
                                                      len(rows), len(cases)),
         "Commit %s. Load average (1, 5, 15 min) at the start: %s; at the end: %s (the machine was shared with "
         "other engineers' builds and tests).\n"
         % (commit, ", ".join("%.1f" % v for v in load_start), ", ".join("%.1f" % v for v in os.getloadavg()))]
    L += accuracy_tables(rows)
    L += ["\n## Localisation\n",
          "Centre error (C localiser vs the ground-truth bounding-box centre): mean %.2f mm, std %.2f, max %.2f.\n"
          % (statistics.mean(centre_err), statistics.stdev(centre_err), max(centre_err)),
          "## Speed and memory\n",
          "- CT to mesh (`avm infer`, whole process work incl. reading template, model and CT, writing the mesh): "
          "median %.3f s, min %.3f, max %.3f (target <= 1 s); CPU time (user + sys) of the process: median %.3f s.\n"
          % (statistics.median(totals), min(totals), max(totals), statistics.median(cpus)),
          "- Network part, UNet-Disp forward + node sampling: C/OpenCV dnn median %.4f s, PyTorch (same weights, same "
          "crop, 2 threads, best of %d) median %.4f s: speed-up %.2fx (target >= 1.5x).\n"
          % (statistics.median(c_unet), a.torch_repeats, statistics.median(t_unet),
             statistics.median(t_unet) / statistics.median(c_unet)),
          "- Nodes C vs PyTorch on the same crop: max difference %.2e mm.\n" % max(node_diff),
          "- Peak RSS of `avm infer`: median %.0f MB, max %.0f MB (target <= 1024 MB).\n"
          % (statistics.median(rss), max(rss))]
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, "w") as f:
        f.write("\n".join(L) + "\n")
    print("\n".join(L))


if __name__ == "__main__":
    main()
