#!/usr/bin/python3
"""Solid (C3D8R) export of FITTED meshes of a synthetic cohort: does it succeed, the hex scaled
Jacobian distribution (Verdict's value written in the .vtu, checked against a numpy recomputation),
what the offset had to do (untangling moves, thinned nodes), and CalculiX on one of them.

For each case of `avm synth --count N --seed S --no-ct` (the surfaces do not depend on --no-ct):
  avm fit --case case_XXXX --out fit.vtp                      (default template, 9837 nodes)
  avm export --mesh fit.vtp --solid --layers 2 --out solid.vtu (and .inp with --demo-step)
(--also NAME=MESH adds other fitted meshes, e.g. the one `avm demo` writes, with CalculiX on each)
and the same with the coarse template of the tests (48 x 10 wall, 15 x 7 leaflets), then ccx on
the first default-template case whose export succeeded.

usage: bench_fe_solid.py AVM_BINARY WORK_DIR [--count 10] [--seed 7] [--also NAME=MESH] [--results results/fe.md]
       bench_fe_solid.py --markdown-from results/fe_solid_raw.json   (re-render fe.md)
"""
import argparse
import datetime
import json
import os
import re
import subprocess
import sys
import time

import meshio
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "Python"))
from check_fe_export import hex_scaled_jacobian  # noqa: E402


SJ_BINS = [(-np.inf, 0.0), (0.0, 0.01), (0.01, 0.1), (0.1, 0.2), (0.2, 0.5), (0.5, 0.8), (0.8, 1.0)]
SJ_BIN_NAMES = ["<=0", "0-0.01", "0.01-0.1", "0.1-0.2", "0.2-0.5", "0.5-0.8", "0.8-1"]


def sh(*args, cwd=None, env=None):
    t0 = time.monotonic()
    p = subprocess.run([str(a) for a in args], capture_output=True, text=True, cwd=cwd, env=env)
    return p, time.monotonic() - t0


def export_case(avm, mesh, out_dir, tag):
    vtu = os.path.join(out_dir, f"{tag}_solid.vtu")
    inp = os.path.join(out_dir, f"{tag}_solid.inp")
    p, secs = sh(avm, "export", "--mesh", mesh, "--solid", "--layers", "2", "--out", vtu)
    row = {"tag": tag, "ok": p.returncode == 0, "export_s": round(secs, 2)}
    if p.returncode != 0:
        row["error"] = p.stderr.strip().split("error: ", 1)[-1]
        return row, None
    sh(avm, "export", "--mesh", mesh, "--solid", "--layers", "2", "--demo-step", "--out", inp)
    m = meshio.read(vtu)
    hexes = np.concatenate([c.data for c in m.cells])
    sj_np = hex_scaled_jacobian(m.points, hexes)
    sj = np.concatenate(m.cell_data["ScaledJacobian"])
    row.update(sj_p05=float(np.percentile(sj, 5)), sj_p25=float(np.percentile(sj, 25)),
               sj_hist=[int(np.count_nonzero((sj > lo) & (sj <= hi))) for lo, hi in SJ_BINS])
    row.update(hexes=len(hexes), sj_min=float(sj.min()), sj_p01=float(np.percentile(sj, 1)),
               sj_median=float(np.median(sj)), sj_below_0_2=int(np.count_nonzero(sj < 0.2)),
               sj_numpy_max_diff=float(np.abs(sj - sj_np).max()), inverted=int(np.count_nonzero(sj <= 0)))
    # Directions consistent per component: the through-thickness vector of every hex against its
    # bottom face's vector area, and the wall growing away from the axis (inflow -> outflow).
    x = m.points
    comp = np.concatenate(m.cell_data["ComponentId"])
    up = x[hexes[:, 4:]].mean(1) - x[hexes[:, :4]].mean(1)
    area = np.cross(x[hexes[:, 2]] - x[hexes[:, 0]], x[hexes[:, 3]] - x[hexes[:, 1]])
    cos = np.einsum("ij,ij->i", up, area) / (np.linalg.norm(up, axis=1) * np.linalg.norm(area, axis=1))
    n = len(x) // 3
    inflow = x[:n][m.point_data["set_wall_inflow"][:n] == 1].mean(0)
    outflow = x[:n][m.point_data["set_wall_outflow"][:n] == 1].mean(0)
    axis = (outflow - inflow) / np.linalg.norm(outflow - inflow)
    wall = comp == 0
    radial = x[hexes[wall, :4]].mean(1) - inflow
    radial -= np.outer(radial @ axis, axis)
    row.update(against_face=[int(np.count_nonzero(cos[comp == c] <= 0)) for c in range(4)], min_cos_face=float(cos.min()),
               wall_outward_pct=float(100 * np.mean(np.einsum("ij,ij->i", up[wall], radial) > 0)))
    out = p.stdout
    g = re.search(r"(\d+) surface quad corners folded.*?(\d+) directions turned, (\d+) surface nodes moved .*?max ([\d.]+) mm; "
                  r"(\d+) of them node set members", out)
    row["tangled_corners"], row["dirs_turned"], row["nodes_moved"], row["max_move_mm"], row["set_nodes_moved"] = (
        (int(g[1]), int(g[2]), int(g[3]), float(g[4]), int(g[5])) if g else (0, 0, 0, 0.0, 0))
    g = re.search(r"thickness reduced below nominal at (\d+) nodes \((\d+) elements.*?\):(.*)", out)
    row["thinned_nodes"], row["thinned_elements"], row["thinned_detail"] = (int(g[1]), int(g[2]), g[3].strip()) if g else (0, 0, "")
    g = re.search(r"largest tilt from the node normal ([\d.]+) deg\), (\d+) relaxation passes", out)
    row["max_tilt_deg"], row["relax_passes"] = (float(g[1]), int(g[2])) if g else (None, None)
    shift = m.point_data["SurfaceShift"][: len(m.points) // 3]
    row["moved_p99_mm"] = float(np.percentile(shift[shift > 0], 99)) if np.any(shift > 0) else 0.0
    return row, inp


# avm measure on the fitted mesh against the case's truth.json (the generating shape's measures):
# (our key, truth key, per-leaflet/commissure index or None). The truth's annulus is taken at z = 0
# of the valve frame, ours in the plane through the hinges (tilted when the hinge offsets differ),
# so that row compares two definitions and is reported, not judged.
MEASURE_PAIRS = [("annulus_area_diameter", "annulus_diameter_mm", None), ("sinus_diameter", "sinus_diameter_mm", None),
                 ("stj_diameter", "stj_diameter_mm", None), ("commissure_height", "commissure_heights_mm", 3),
                 ("geometric_height", "geometric_height_mm", 3), ("free_edge_length", "free_edge_length_mm", 3),
                 ("effective_height", "effective_height_mm", 3)]
FITTED_MEASURE_TOL_MM = 1.0  # stated tolerance for FITTED meshes (fit Hausdorff 0.4-0.8 mm, results/fit.md)


def measure_errors(avm, mesh, case):
    out = os.path.join(case, "measures_default.json")
    p, _ = sh(avm, "measure", "--mesh", mesh, "--json", out)
    if p.returncode != 0:
        return {"error": p.stderr.strip()[-200:]}
    got, truth = json.load(open(out)), json.load(open(os.path.join(case, "truth.json")))["measures"]
    err = {}
    for ours, theirs, n in MEASURE_PAIRS:
        if n is None:
            err[ours] = abs(got[ours] - truth[theirs])
        else:
            err[ours] = max(abs(got[ours][k] - truth[theirs][k]) for k in range(n))
    err["closed"] = bool(got["closed"])
    return err


def run_ccx(inp):
    d, job = os.path.dirname(inp), os.path.basename(inp)[:-4]
    p, secs = sh("ccx", "-i", job, cwd=d, env=dict(os.environ, OMP_NUM_THREADS="1"))
    log = p.stdout + p.stderr
    res = {"case": inp, "exit": p.returncode, "seconds": round(secs, 1), "finished": "Job finished" in log,
           "errors": log.count("*ERROR"), "tie_nodes_missed": 0}
    miss = os.path.join(d, f"{job}_WarnNodeMissTiedContact.nam")
    if "no tied MPC" in log and os.path.exists(miss):
        res["tie_nodes_missed"] = sum(1 for line in open(miss) if line.strip() and not line.startswith("*"))
    u, block = {}, None
    for line in open(os.path.join(d, job + ".dat")) if os.path.exists(os.path.join(d, job + ".dat")) else []:
        if "displacements" in line:
            block = line.split(" set ")[1].split()[0]
            u[block] = []
        elif block and len(line.split()) == 4:
            u[block].append([float(v) for v in line.split()[1:]])
    for k, v in u.items():
        res[f"max_U_{k}"] = round(float(np.linalg.norm(np.array(v), axis=1).max()), 4)
    return res


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--markdown-from":  # re-render a raw JSON file
        raw = json.load(open(sys.argv[2]))
        write_md(os.path.join(os.path.dirname(sys.argv[2]), "fe.md"), raw["meta"], raw["rows"], raw["ccx"])
        return
    ap = argparse.ArgumentParser()
    ap.add_argument("avm")
    ap.add_argument("work")
    ap.add_argument("--count", type=int, default=10)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--also", action="append", default=[], help="NAME=MESH: also export (and ccx) this fitted mesh")
    ap.add_argument("--results", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "results", "fe.md"))
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    cohort = os.path.join(a.work, "cohort")
    p, secs = sh(a.avm, "synth", "--count", a.count, "--seed", a.seed, "--no-ct", "--out", cohort)
    if p.returncode != 0:
        sys.exit(f"synth failed: {p.stderr}")
    coarse = os.path.join(a.work, "coarse.vtp")
    sh(a.avm, "template", "--out", coarse, "--wall-columns", 48, "--wall-rows-below", 4, "--wall-rows-above", 6,
       "--leaflet-u", 15, "--leaflet-v", 7)
    rows, ccx_inp = [], None
    for i in range(a.count):
        case = os.path.join(cohort, f"case_{i:04d}")
        for tpl, tag in ((None, "default"), (coarse, "coarse")):
            fit = os.path.join(case, f"fit_{tag}.vtp")
            p, fit_s = sh(a.avm, "fit", "--case", case, "--out", fit, "--quiet", *(["--template", tpl] if tpl else []))
            if p.returncode != 0:
                rows.append({"case": i, "template": tag, "ok": False, "error": "fit failed: " + p.stderr.strip()[-200:]})
                continue
            row, inp = export_case(a.avm, fit, case, tag)
            row.update(case=i, template=tag, fit_s=round(fit_s, 2))
            if tag == "default":
                row["measure_errors"] = measure_errors(a.avm, fit, case)
            rows.append(row)
            print(json.dumps(row), flush=True)
            if tag == "default" and row["ok"] and ccx_inp is None:
                ccx_inp, ccx_fit = inp, fit
    ccx = run_ccx(ccx_inp) if ccx_inp else None
    if ccx:  # the shell export of the same fitted mesh, same load case
        shell_inp = os.path.join(os.path.dirname(ccx_inp), "default_shell.inp")
        p, _ = sh(a.avm, "export", "--mesh", ccx_fit, "--demo-step", "--out", shell_inp)
        ccx["shell"] = run_ccx(shell_inp) if p.returncode == 0 else {"export_error": p.stderr.strip()}
    print(json.dumps(ccx))
    for item in a.also:
        name, mesh = item.split("=", 1)
        d = os.path.join(a.work, name)
        os.makedirs(d, exist_ok=True)
        row, inp = export_case(a.avm, mesh, d, name)
        row.update(case=name, template="also", mesh=mesh)
        if inp:
            row["ccx"] = run_ccx(inp)
        rows.append(row)
        print(json.dumps(row), flush=True)
    raw = os.path.join(os.path.dirname(a.results), "fe_solid_raw.json")
    load = open("/proc/loadavg").read().split()[:3]
    meta = {"date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), "nproc": os.cpu_count(),
            "loadavg": load, "seed": a.seed, "count": a.count, "avm": a.avm,
            "commit": subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                     cwd=os.path.dirname(os.path.abspath(__file__))).stdout.strip()}
    json.dump({"meta": meta, "rows": rows, "ccx": ccx}, open(raw, "w"), indent=1)
    write_md(a.results, meta, rows, ccx)


def write_md(path, meta, rows, ccx):
    L = []
    L.append("# Solid FE export of fitted meshes (issue 7)\n")
    L.append(f"Produced by `Testing/Benchmarks/bench_fe_solid.py` on {meta['date']}, tree at commit {meta['commit']} "
             f"(plus uncommitted work of others in the shared tree); machine: {meta['nproc']} cores, load average "
             f"{' '.join(meta['loadavg'])} at the end (a network trains in the background). Raw rows: "
             "`results/fe_solid_raw.json`.\n")
    L.append(f"Cohort: `avm synth --count {meta['count']} --seed {meta['seed']} --no-ct` (100k-triangle surfaces, "
             "0.2 mm noise); each case fitted with `avm fit` (default template, 9837 nodes, and the tests' coarse "
             "template, 843 nodes), then `avm export --solid --layers 2` (wall 1.8 mm outward from the lumen surface, "
             "leaflets 0.4 mm centred). Scaled Jacobian: Verdict's (vtkMeshQuality) per hex, from the .vtu; a numpy "
             "recomputation (8 corners + centre) agrees to the max difference given.\n")
    for tag in ("default", "coarse", "also"):
        rs = [r for r in rows if r.get("template") == tag]
        if not rs:
            continue
        ok = [r for r in rs if r["ok"]]
        title = f"{tag} template" if tag != "also" else "other fitted meshes (--also)"
        L.append(f"\n## {title}: {len(ok)} of {len(rs)} fitted meshes exported as solids\n")
        if tag == "also":
            for r in rs:
                L.append(f"- {r['case']}: `{r['mesh']}`" + (f"; CalculiX: {json.dumps(r['ccx'])}" if r.get("ccx") else ""))
            L.append("")
        L.append("| case | hexes | SJ min | SJ p01 | SJ median | SJ<0.2 | inverted | tangled corners | nodes moved (set members) "
                 "| max move mm | thinned nodes (elements) | thinnest per component | max tilt deg | hexes against own face "
                 "(wall/L0/L1/L2); min cos | wall outward % | export s |")
        L.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        for r in rs:
            if not r["ok"]:
                L.append(f"| {r['case']} | refused: {r.get('error', '').split(': fe: ')[-1][:170]} |||||||||||||||")
                continue
            L.append(f"| {r['case']} | {r['hexes']} | {r['sj_min']:.3g} | {r['sj_p01']:.3f} | {r['sj_median']:.3f} | "
                     f"{r['sj_below_0_2']} | {r['inverted']} | {r['tangled_corners']} | {r['nodes_moved']} "
                     f"({r['set_nodes_moved']}) | {r['max_move_mm']:.3f} | {r['thinned_nodes']} ({r['thinned_elements']}) | "
                     f"{r['thinned_detail'] or '-'} | {r['max_tilt_deg']} | {'/'.join(map(str, r['against_face']))}; "
                     f"{r['min_cos_face']:.3f} | {r['wall_outward_pct']:.2f} | {r['export_s']} |")
        if ok and "sj_hist" in ok[0]:
            L.append("\nScaled Jacobian distribution per case (hex counts per bin; percentiles):\n")
            L.append("| case | " + " | ".join(SJ_BIN_NAMES) + " | p01 | p05 | p25 | median |")
            L.append("|---" * (len(SJ_BIN_NAMES) + 5) + "|")
            for r in ok:
                L.append(f"| {r['case']} | " + " | ".join(str(v) for v in r["sj_hist"]) +
                         f" | {r['sj_p01']:.3f} | {r['sj_p05']:.3f} | {r['sj_p25']:.3f} | {r['sj_median']:.3f} |")
        if ok:
            mins = np.array([r["sj_min"] for r in ok])
            L.append(f"\nOver the {len(ok)} exported: SJ min {mins.min():.3g} (worst case), median of the per-case "
                     f"p01 {np.median([r['sj_p01'] for r in ok]):.3f}, median of the per-case medians "
                     f"{np.median([r['sj_median'] for r in ok]):.3f}; inverted hexes: "
                     f"{sum(r['inverted'] for r in ok)}; numpy vs Verdict max difference "
                     f"{max(r['sj_numpy_max_diff'] for r in ok):.1e}.\n")
    ms = [r for r in rows if r.get("template") == "default" and isinstance(r.get("measure_errors"), dict)
          and "error" not in r["measure_errors"]]
    if ms:
        L.append("\n## Measurements of the fitted default-template meshes against truth.json\n")
        L.append(f"`avm measure --mesh fit_default.vtp` against the case's `truth.json` measures (the generating shape); "
                 f"largest |error| in mm over the leaflets/commissures of a case. Stated tolerance for fitted meshes: "
                 f"{FITTED_MEASURE_TOL_MM} mm (the fit's own error is 0.4-0.8 mm Hausdorff). The annulus row compares "
                 "two definitions (truth: z = 0 of the valve frame; ours: the plane through the hinges) and is not "
                 "judged.\n")
        keys = [k for k, _, _ in MEASURE_PAIRS]
        L.append("| case | " + " | ".join(keys) + " | closed |")
        L.append("|---" * (len(keys) + 2) + "|")
        for r in ms:
            e = r["measure_errors"]
            L.append(f"| {r['case']} | " + " | ".join(f"{e[k]:.3f}" for k in keys) + f" | {e['closed']} |")
        judged = keys[1:]
        within = sum(all(r["measure_errors"][k] <= FITTED_MEASURE_TOL_MM for k in judged) for r in ms)
        worst = {k: max(r["measure_errors"][k] for r in ms) for k in keys}
        L.append(f"\n{within} of {len(ms)} cases have every judged measure within {FITTED_MEASURE_TOL_MM} mm; worst per "
                 "measure: " + ", ".join(f"{k} {v:.3f}" for k, v in worst.items()) + ".\n")
    L.append("\n## CalculiX\n")
    if ccx:
        L.append(f"`ccx -i` (OMP_NUM_THREADS=1) on `{os.path.basename(os.path.dirname(ccx['case']))}/"
                 f"{os.path.basename(ccx['case'])}` (rims clamped, 0.0107 MPa on the leaflets, placeholder linear "
                 f"elastic E 2 MPa, nu 0.45, NLGEOM off, so displacements are only a sanity check): exit {ccx['exit']}, "
                 f"'Job finished' {ccx['finished']}, *ERROR lines {ccx['errors']}, {ccx['seconds']} s; tie slave nodes "
                 f"without a master face: {ccx['tie_nodes_missed']}; max |U| "
                 + ", ".join(f"{k[6:]} {v} mm" for k, v in ccx.items() if k.startswith("max_U_")) + ".\n")
        sh_ = ccx.get("shell")
        if sh_ and "exit" in sh_:
            L.append(f"Shell (S4R) export of the same fitted mesh, same load case: exit {sh_['exit']}, 'Job finished' "
                     f"{sh_['finished']}, *ERROR lines {sh_['errors']}, {sh_['seconds']} s; max |U| "
                     + ", ".join(f"{k[6:]} {v} mm" for k, v in sh_.items() if k.startswith("max_U_")) + ".\n")
        elif sh_:
            L.append(f"Shell export of the same fitted mesh failed: {sh_}\n")
    else:
        L.append("No default-template case exported, so CalculiX did not run.\n")
    open(path, "w").write("\n".join(L) + "\n")
    print("wrote", path)


if __name__ == "__main__":
    main()
