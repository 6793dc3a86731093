#!/usr/bin/python3
"""Turn bench_fit's raw JSON (fit.json, peer.json, peer_metrics.json) into results/fit.md."""
import json, os, statistics, subprocess, sys, datetime

raw, out = sys.argv[1], sys.argv[2]
fit = json.load(open(os.path.join(raw, "fit.json")))
pj = os.path.join(raw, "peer.json")
peer = json.load(open(pj)) if os.path.exists(pj) and os.path.getsize(pj) else None
pm = json.load(open(os.path.join(raw, "peer_metrics.json"))) if os.path.exists(os.path.join(raw, "peer_metrics.json")) else None
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
cases = fit["cases"]
L = []
L.append("# Template fitting benchmark (avm_fit_run, default template, 9837 nodes)\n")
L.append(f"Machine: nproc {os.cpu_count()}, CPU {cpu}; date {datetime.date.today()}; commit {commit}. "
         "Other engineers were building and testing on the same 2 cores during the run, so times are pessimistic.\n")
def load(name):
    f = os.path.join(raw, name)
    return open(f).read().strip() if os.path.exists(f) else "not recorded"
L.append(f"Load average (/proc/loadavg) before the run: {load('load_before.txt')}; after: {load('load_after.txt')}.\n")
L.append("Cases: generated from avm_valve_shape with random shape parameters and a random rigid pose, "
         "~100k irregular target triangles, curves with random point counts, even cases noise-free, odd cases "
         "Gaussian vertex noise 0.25 or 0.5 mm (Testing/Cxx/fit_test_targets.h).\n")
L.append("| case | noise mm | triangles | status | fit s | interior node->surface max mm | polyline node->polyline max mm | polyline node->surface max mm | landmark max mm | Hausdorff mm | SJ min | frac min angle>=30 | aspect median | aspect wall / leaflets |")
L.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for c in cases:
    L.append(f"| {c['case']} | {c['noise_mm']} | {c['triangles']} | {c['status']} | {c['fit_seconds']:.3f} | {c['interior_node_surface_max_mm']:.2e} | "
             f"{c['polyline_node_max_mm']:.2e} | {c['polyline_node_surface_max_mm']:.3f} | {c['landmark_max_mm']:.3f} | {c['hausdorff_mm']:.3f} | "
             f"{c['scaled_jacobian_min']:.3f} | {c['fraction_min_angle_ge_30']:.4f} | {c['aspect_ratio_median']:.3f} | "
             + " / ".join(f"{a:.3f}" for a in c.get("aspect_ratio_median_by_component", [])) + " |")
clean = [c for c in cases if c["noise_mm"] == 0]
noisy = [c for c in cases if c["noise_mm"] > 0]
def mx(k, s): return max(c[k] for c in s)
L.append("")
L.append(f"Median fit time (100k triangles): {fit['median_fit_seconds_100k']:.3f} s (target <= 2 s).")
L.append(f"Cases with min angle >= 30 on at least 99% of quads: {sum(c['fraction_min_angle_ge_30'] >= 0.99 for c in cases)} of {len(cases)}.")
L.append(f"Worst over noise-free cases: Hausdorff {mx('hausdorff_mm', clean):.3f} mm; over noisy cases {mx('hausdorff_mm', noisy):.3f} mm.")
L.append(f"Worst interior node->surface {mx('interior_node_surface_max_mm', cases):.2e} mm; worst polyline node->polyline {mx('polyline_node_max_mm', cases):.2e} mm; "
         f"worst landmark {mx('landmark_max_mm', cases):.3f} mm; cases with an inverted quad (SJ min <= 0): {sum(c['scaled_jacobian_min'] <= 0 for c in cases)} of {len(cases)}; "
         f"cases with an interior node > 0.01 mm off its surface: {sum(c['interior_node_surface_max_mm'] > 0.01 for c in cases)} of {len(cases)}; min scaled Jacobian {min(c['scaled_jacobian_min'] for c in cases):.3f}; "
         f"min fraction of quads with min angle >= 30: {min(c['fraction_min_angle_ge_30'] for c in cases):.4f}; "
         f"max median aspect ratio {mx('aspect_ratio_median', cases):.3f}.\n")
if peer and pm:
    L.append("## PyTorch/Adam peer, case 0, same run\n")
    L.append(f"torch {peer['torch']}, {peer['threads']} threads. Peer stages (s): " + ", ".join(f"{k} {v:.2f}" for k, v in peer["stages"].items()))
    L.append("")
    L.append("| | seconds | mean node->surface mm | interior max mm | Hausdorff mm | SJ min | frac angle>=30 | aspect median |")
    L.append("|---|---|---|---|---|---|---|---|")
    for name, sec, m in (("avm_fit (Ceres)", pm["ours_seconds"], pm["ours"]), ("PyTorch Adam peer", peer["peer_seconds"], pm["peer"])):
        L.append(f"| {name} | {sec:.3f} | {m['mean_node_surface_mm']:.2e} | {m['interior_node_surface_max_mm']:.2e} | {m['hausdorff_mm']:.3f} | {m['scaled_jacobian_min']:.3f} | {m['fraction_min_angle_ge_30']:.4f} | {m['aspect_ratio_median']:.3f} |")
    L.append(f"\nSpeed-up: {peer['peer_seconds'] / pm['ours_seconds']:.1f}x (target >= 20x).\n")
L.append("## Scaling (noise 0.25 mm)\n")
L.append("| target triangles | status | fit s |")
L.append("|---|---|---|")
for s in fit["scaling"]:
    L.append(f"| {s['triangles']} | {s['status']} | {s['fit_seconds']:.3f} |")
open(out, "w").write("\n".join(L) + "\n")
