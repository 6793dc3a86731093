#!/usr/bin/python3
"""Test-time refinement (avm infer --refine, avm_refine.h) measured with and without, per valve family.

  /usr/bin/python3 Testing/Benchmarks/bench_refine.py --avm build/bin/avm \
      --family 1=WORK1 --family 2=WORK2 [--cases 8] [--variants stored,truecentre] [--out results/refine.md]

WORKn holds cohort/ (an `avm synth` cohort with CTs and truth.json) and gt/case_XXXX.vtk (`avm fit` of the
case's surfaces: the ground truth), as for bench_generalisation.py, whose case choice and summaries this
reuses: family 1 its test split, any other family (never trained on) all its cases, the first --cases.
For every case, variant (stored: the CT as it is; truecentre: the crop centred on the ground truth's centre,
the shape network without the localiser's error) and mode (plain, refine): `avm infer [--refine] --timings`
in a fresh process (wall clock and CPU seconds by wait4), `avm evaluate` against the ground truth (whole and
per-region APPD, Chamfer, Hausdorff, landmarks) and `avm measure` (open or closed, against truth.json's
"closed"; the ground-truth fit is measured too). Raw rows go to --raw (JSON).
"""
import argparse, json, os, platform, statistics, subprocess, sys, tempfile, time
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from bench_generalisation import C, summary  # noqa: E402  (avm_net_common and the median/mean summary)
from bench_common import LANDMARKS, REGIONS, run_waited  # noqa: E402

MODES = ["plain", "refine"]


def cases_of(fam, work, n):
    cohort = os.path.join(work, "cohort")
    allc = sorted(c for c in os.listdir(cohort) if c.startswith("case_") and
                  os.path.exists(os.path.join(work, "gt", c + ".vtk")) and
                  os.path.exists(os.path.join(cohort, c, "ct.nii.gz")))
    test = [c for c in allc if json.load(open(os.path.join(cohort, c, "truth.json"))).get("split") == "test"]
    return ((test or allc) if fam == "1" else allc)[:n]


def measure(avm, mesh, tmp):
    js = os.path.join(tmp, "measure.json")
    p = subprocess.run([avm, "measure", "--mesh", mesh, "--json", js], capture_output=True, text=True)
    if p.returncode != 0:
        return None, None
    m = json.load(open(js))
    return m.get("closed"), m.get("orifice_opening")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--avm", required=True)
    ap.add_argument("--family", action="append", required=True, help="N=WORK")
    ap.add_argument("--cases", type=int, default=8)
    ap.add_argument("--variants", default="stored,truecentre")
    ap.add_argument("--out", default=os.path.join(HERE, "results", "refine.md"))
    ap.add_argument("--raw", default=os.path.join(HERE, "results", "refine_raw.json"))
    ap.add_argument("--notes", default="", help="a Markdown file appended under Notes")
    a = ap.parse_args()
    fams = [f.split("=", 1) for f in a.family]
    variants = a.variants.split(",")
    tmp = tempfile.mkdtemp(prefix="avm_bench_refine_")
    load_start = os.getloadavg()
    t_start = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    commit = subprocess.run(["git", "-C", os.path.join(HERE, "..", ".."), "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True).stdout.strip()
    rows, gts = [], []
    for fam, work in fams:
        for case in cases_of(fam, work, a.cases):
            cd = os.path.join(work, "cohort", case)
            gtp = os.path.join(work, "gt", case + ".vtk")
            gtn = C.read_vtk_points(gtp)
            centre = 0.5 * (gtn.min(0) + gtn.max(0))
            truth_closed = json.load(open(os.path.join(cd, "truth.json"))).get("measures", {}).get("closed")
            closed, opening = measure(a.avm, gtp, tmp)
            gts.append(dict(family=fam, case=case, truth_closed=truth_closed, closed=closed, opening=opening))
            for var in variants:
                extra = ["--centre", "%.6f,%.6f,%.6f" % tuple(centre)] if var == "truecentre" else []
                for mode in MODES:
                    pred = os.path.join(tmp, "pred.vtk")
                    cmd = [a.avm, "infer", "--ct", os.path.join(cd, "ct.nii.gz"), "--out", pred, "--timings"] + extra
                    code, out, err, rss, cpu = run_waited(cmd + (["--refine"] if mode == "refine" else []))
                    row = dict(family=fam, case=case, variant=var, mode=mode, ok=code == 0, rss_mb=rss, cpu_s=cpu,
                               truth_closed=truth_closed)
                    if code == 0:
                        tm = json.loads(out.strip().splitlines()[-1])
                        ev = os.path.join(tmp, "ev.json")
                        subprocess.run([a.avm, "evaluate", "--mesh", pred, "--reference", gtp, "--json", ev, "--quiet"],
                                       check=True, capture_output=True)
                        j = json.load(open(ev))
                        row.update(total_s=tm["total_s"], refine_s=tm.get("refine_s"),
                                   node_dist=float(np.linalg.norm(C.read_vtk_points(pred) - gtn, axis=1).mean()))
                        for r in REGIONS:
                            for k in ("appd", "chamfer", "hausdorff"):
                                row["%s_%s" % (r, k)] = j["regions"][r][k]
                        for lm in LANDMARKS:
                            row["lm_" + lm] = j["landmarks"][lm]["error"]
                        row["lm_mean"] = float(np.mean([row["lm_" + lm] for lm in LANDMARKS]))
                        row["closed"], row["opening"] = measure(a.avm, pred, tmp)
                    else:
                        row["error"] = err.strip()[-300:]
                    rows.append(row)
                    print("family %s %s %-10s %-6s %s" % (fam, case, var, mode, (
                        "APPD %.3f Chamfer %.3f HD %.2f  %.2f s (refine %.2f)  closed %s (truth %s)" % (
                            row["whole_appd"], row["whole_chamfer"], row["whole_hausdorff"], row["total_s"],
                            row["refine_s"] or 0, row["closed"], truth_closed)) if code == 0 else "FAILED " + row["error"]),
                          flush=True)
            with open(a.raw, "w") as f:
                json.dump({"rows": rows, "ground_truth": gts}, f, indent=0)
    write_report(a, rows, gts, fams, variants, commit, t_start, load_start)


def write_report(a, rows, gts, fams, variants, commit, t_start, load_start):
    L = ["# Test-time refinement: predicted meshes pulled onto the CT, with and without\n",
         "Run %s to %s on %s (%d cores), commit %s, by Testing/Benchmarks/bench_refine.py. Load average (1, 5, 15 min) "
         "at the start %s, at the end %s (shared machine: times are wall clock under that load; CPU seconds by wait4). "
         "Model: the default (`avm infer` without --model). Families: %s.\n"
         % (t_start, time.strftime("%H:%M UTC", time.gmtime()), platform.node(), os.cpu_count(), commit,
            ", ".join("%.1f" % v for v in load_start), ", ".join("%.1f" % v for v in os.getloadavg()),
            "; ".join("%s = %s" % (f, w) for f, w in fams)),
         "Ground truth: `avm fit` of each case's own surfaces. plain = `avm infer`, refine = `avm infer --refine` "
         "(avm_refine.h defaults). Medians over cases (mean in brackets).\n",
         "## Whole valve\n",
         "| family | variant | mode | cases | whole APPD | Chamfer | Hausdorff | mean node dist | landmarks (mean of 6) | "
         "CT to mesh (s) | of it refine (s) | CPU (s) |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def sel(fam, var, mode):
        return [r for r in rows if r["family"] == fam and r["variant"] == var and r["mode"] == mode and r["ok"]]

    def f(ok, key):
        s = summary(ok, key)
        return "%.2f (%.2f)" % (s[0], s[1]) if s else "-"
    for fam, _ in fams:
        for var in variants:
            for mode in MODES:
                ok = sel(fam, var, mode)
                if ok:
                    L.append("| %s | %s | %s | %d | %s |" % (fam, var, mode, len(ok), " | ".join(
                        f(ok, k) for k in ("whole_appd", "whole_chamfer", "whole_hausdorff", "node_dist", "lm_mean",
                                           "total_s", "refine_s", "cpu_s"))))
    L += ["\n## Per region (APPD / Chamfer / Hausdorff, medians)\n",
          "| family | variant | mode | " + " | ".join(REGIONS) + " |", "|---|---|---|" + "---|" * len(REGIONS)]
    for fam, _ in fams:
        for var in variants:
            for mode in MODES:
                ok = sel(fam, var, mode)
                if ok:
                    L.append("| %s | %s | %s | %s |" % (fam, var, mode, " | ".join(
                        "%.2f / %.2f / %.2f" % tuple(statistics.median([r["%s_%s" % (reg, k)] for r in ok])
                                                     for k in ("appd", "chamfer", "hausdorff")) for reg in REGIONS)))
    L += ["\n## Per case: whole APPD plain -> refine (mm)\n",
          "| family | variant | " + " | ".join(sorted({r["case"] for r in rows})) + " |",
          "|---|---|" + "---|" * len({r["case"] for r in rows})]
    for fam, _ in fams:
        for var in variants:
            cells = []
            for case in sorted({r["case"] for r in rows}):
                p = [r for r in sel(fam, var, "plain") if r["case"] == case]
                q = [r for r in sel(fam, var, "refine") if r["case"] == case]
                cells.append("%.2f -> %.2f" % (p[0]["whole_appd"], q[0]["whole_appd"]) if p and q else "")
            L.append("| %s | %s | %s |" % (fam, var, " | ".join(cells)))
    L += ["\n## Landmark errors (mm, medians)\n",
          "| family | variant | mode | " + " | ".join(LANDMARKS) + " |", "|---|---|---|" + "---|" * len(LANDMARKS)]
    for fam, _ in fams:
        for var in variants:
            for mode in MODES:
                ok = sel(fam, var, mode)
                if ok:
                    L.append("| %s | %s | %s | %s |" % (fam, var, mode, " | ".join(
                        "%.2f" % statistics.median([r["lm_" + lm] for r in ok]) for lm in LANDMARKS)))
    L += ["\n## Open or closed (`avm measure`) against truth.json\n",
          "| family | source | closed read closed | open read open | widest passage, closed valves (mm) | "
          "widest passage, open valves (mm) |", "|---|---|---|---|---|---|"]

    def oc(items, label, fam):
        ok = [r for r in items if r.get("closed") is not None and r.get("truth_closed") is not None]
        nc = [r for r in ok if r["truth_closed"]]
        no = [r for r in ok if not r["truth_closed"]]

        def rng(v):
            v = [x for x in v if x is not None]
            return "%.1f-%.1f" % (min(v), max(v)) if v else "-"
        L.append("| %s | %s | %d/%d | %d/%d | %s | %s |" % (
            fam, label, sum(1 for r in nc if r["closed"]), len(nc), sum(1 for r in no if not r["closed"]), len(no),
            rng([r["opening"] for r in nc]), rng([r["opening"] for r in no])))
    for fam, _ in fams:
        oc([g for g in gts if g["family"] == fam], "ground-truth fit", fam)
        for var in variants:
            for mode in MODES:
                oc(sel(fam, var, mode), "%s %s" % (var, mode), fam)
    bad = [r for r in rows if not r["ok"]]
    if bad:
        L += ["\n## Failed runs\n"] + ["- family %s %s %s %s: %s" % (r["family"], r["case"], r["variant"], r["mode"],
                                                                    r.get("error", "")) for r in bad]
    if a.notes and os.path.exists(a.notes):
        L += ["\n## Notes\n", open(a.notes).read()]
    with open(a.out, "w") as fh:
        fh.write("\n".join(L) + "\n")
    print("\n".join(L))


if __name__ == "__main__":
    main()
