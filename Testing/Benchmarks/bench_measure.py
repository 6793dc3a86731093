#!/usr/bin/env python3
"""Valve measurements against the generator's truth (benchmark, not a test).

For each family: `avm synth --family F` makes the cases (with CT when --infer), `avm fit --case`
fits the shipped template, `avm infer --ct` predicts the mesh with the shipped UNet-Disp, and
`avm measure --json` measures both; every measure is compared with the case's truth.json
(keys as in avm_synth.h, definitions as in avm_measure.h). Writes OUT/measure_raw.json (every
case, every measure, the reasons of what was not measurable) and prints the Markdown tables of
results/measure.md: per measure the median, 90th percentile and largest |error| and the mean
signed error; open/closed against truth; counts of not-measurable groups with their reasons.

usage: bench_measure.py --avm build/bin/avm --out DIR [--count 16] [--seed 2101]
                        [--families 1,2] [--infer 1,2] [--model NAME=path.onnx ...] [--no-fit]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

# (measure key in avm measure's JSON, key in truth.json "measures", per-leaflet/commissure triple?)
PAIRS = [
    ("annulus_area_diameter", "annulus_area_diameter_mm", False),
    ("annulus_perimeter_diameter", "annulus_perimeter_diameter_mm", False),
    ("annulus_min_diameter", "annulus_min_diameter_mm", False),
    ("annulus_max_diameter", "annulus_max_diameter_mm", False),
    ("sinus_diameter", "sinus_diameter_mm", False),
    ("stj_diameter", "stj_diameter_mm", False),
    ("commissure_height", "commissure_heights_mm", True),
    ("intercommissural_distance", "intercommissural_distance_mm", True),
    ("geometric_height", "geometric_height_mm", True),
    ("effective_height", "effective_height_mm", True),
    ("free_edge_length", "free_edge_length_mm", True),
]


def run(cmd, log):
    t0 = time.time()
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    log.append({"cmd": cmd, "rc": r.returncode, "seconds": round(time.time() - t0, 3), "tail": r.stdout[-400:]})
    return r.returncode


def errors(meas, truth):
    """Signed errors per measure (None where either side has no number)."""
    out = {}
    for mk, tk, triple in PAIRS:
        got, want = meas.get(mk), truth.get(tk)
        if want is None:
            out[mk] = None
        elif triple:
            out[mk] = [None if g is None else g - w for g, w in zip(got or [None] * 3, want)]
        else:
            out[mk] = None if got is None else got - want
    return out


def summarise(cases, source):
    """Rows: measure, n, median |e|, p90 |e|, max |e|, mean signed e."""
    rows = []
    for mk, _, _ in PAIRS:
        vals = []
        for c in cases:
            e = c.get(source, {}).get("errors", {}).get(mk)
            if e is None:
                continue
            vals.extend(v for v in (e if isinstance(e, list) else [e]) if v is not None)
        if not vals:
            rows.append((mk, 0, None, None, None, None))
            continue
        a = sorted(abs(v) for v in vals)
        p90 = a[min(len(a) - 1, int(round(0.9 * (len(a) - 1))))]
        rows.append((mk, len(vals), statistics.median(a), p90, a[-1], statistics.mean(vals)))
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--avm", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--count", type=int, default=16)
    ap.add_argument("--seed", type=int, default=2101)
    ap.add_argument("--families", default="1,2")
    ap.add_argument("--infer", default="", help="families (e.g. 1,2) whose cases get a CT and a UNet-Disp prediction")
    ap.add_argument("--model", action="append", default=[], help="NAME=path.onnx: predict with this model too "
                    "(source infer_NAME; repeatable); without it the shipped model (source infer)")
    ap.add_argument("--no-fit", action="store_true", help="measure the predictions only (no avm fit)")
    a = ap.parse_args()
    models = [m.split("=", 1) for m in a.model]
    os.makedirs(a.out, exist_ok=True)
    log, cases = [], []
    for fam in [int(f) for f in a.families.split(",")]:
        d = os.path.join(a.out, "family%d" % fam)
        cmd = [a.avm, "synth", "--family", str(fam), "--count", str(a.count), "--seed", str(a.seed), "--out", d]
        infer = str(fam) in a.infer.split(",")
        if not infer:
            cmd.append("--no-ct")
        if run(cmd, log) != 0:
            sys.exit("synth failed: %s" % log[-1])
        for i in range(a.count):
            cd = os.path.join(d, "case_%04d" % i)
            truth = json.load(open(os.path.join(cd, "truth.json")))
            tm = truth["measures"]
            rec = {"family": fam, "case": i, "truth_closed": tm.get("closed"),
                   "mesher": truth.get("surfaces", {}).get("mesher"),
                   "inflow_depth_mm": truth.get("valve_shape", {}).get("inflow_depth_mm")}
            sources = [] if a.no_fit else [("fit", [a.avm, "fit", "--case", cd, "--out", os.path.join(cd, "fit.vtp"),
                                                    "--quiet"])]
            if infer:
                for name, path in (models or [("", "")]):
                    src = "infer_" + name if name else "infer"
                    sources.append((src, [a.avm, "infer", "--ct", os.path.join(cd, "ct.nii.gz"),
                                          "--out", os.path.join(cd, src + ".vtp")] + (["--model", path] if path else [])))
            for name, mk in sources:
                mesh = os.path.join(cd, name + ".vtp")
                js = os.path.join(cd, name + ".measure.json")
                r = {"make_rc": run(mk, log)}
                if r["make_rc"] == 0:
                    r["measure_rc"] = run([a.avm, "measure", "--mesh", mesh, "--json", js], log)
                    r["measure_seconds"] = log[-1]["seconds"]
                    if r["measure_rc"] == 0:
                        m = json.load(open(js))
                        r["errors"] = errors(m, tm)
                        r["closed"] = m["closed"]
                        r["orifice_opening"] = m["orifice_opening"]
                        r["not_measurable"] = m.get("not_measurable", {})
                        r["rim_continuation"] = m.get("rim_continuation", {})
                        r["coaptation_height"] = m.get("coaptation_height")
                    else:
                        r["error"] = log[-1]["tail"]
                else:
                    r["error"] = log[-1]["tail"]
                rec[name] = r
            cases.append(rec)
            print("family %d case %d: truth %s; %s" % (fam, i, "closed" if rec["truth_closed"] else "open", "; ".join(
                "%s %s (passage %.1f mm)%s" % (n, "closed" if rec[n].get("closed") else "open",
                                               rec[n].get("orifice_opening", float("nan")),
                                               " not measurable: " + ",".join(rec[n]["not_measurable"])
                                               if rec[n].get("not_measurable") else "")
                for n, _ in sources if "errors" in rec[n])), flush=True)
    json.dump({"cases": cases, "log": log}, open(os.path.join(a.out, "measure_raw.json"), "w"), indent=1)
    for source in ["fit", "infer"] + ["infer_" + n for n, _ in models]:
        for fam in sorted({c["family"] for c in cases}):
            sub = [c for c in cases if c["family"] == fam and source in c]
            if not sub:
                continue
            ok = [c for c in sub if "errors" in c[source]]
            print("\n### family %d, %s (%d cases, %d measured)\n" % (fam, source, len(sub), len(ok)))
            print("| measure | n | median abs error (mm) | p90 | max | mean signed |")
            print("|---|---|---|---|---|---|")
            for mk, n, med, p90, mx, mean in summarise(ok, source):
                if n == 0:
                    print("| %s | 0 | - | - | - | - |" % mk)
                else:
                    print("| %s | %d | %.3f | %.3f | %.3f | %+.3f |" % (mk, n, med, p90, mx, mean))
            tc = sum(1 for c in ok if c["truth_closed"] and c[source]["closed"])
            to = sum(1 for c in ok if not c["truth_closed"] and not c[source]["closed"])
            nc = sum(1 for c in ok if c["truth_closed"])
            no = len(ok) - nc
            passages_c = [c[source]["orifice_opening"] for c in ok if c["truth_closed"]]
            passages_o = [c[source]["orifice_opening"] for c in ok if not c["truth_closed"]]
            print("\nopen/closed: %d/%d closed read closed, %d/%d open read open; widest passage closed %s, open %s mm"
                  % (tc, nc, to, no,
                     "%.1f-%.1f" % (min(passages_c), max(passages_c)) if passages_c else "-",
                     "%.1f-%.1f" % (min(passages_o), max(passages_o)) if passages_o else "-"))
            reasons = {}
            for c in ok:
                for g, why in c[source]["not_measurable"].items():
                    if g == "coaptation" and not c[source]["closed"]:
                        continue
                    reasons.setdefault(g, []).append("case %d: %s" % (c["case"], why))
            for g, lst in sorted(reasons.items()):
                print("not measurable, %s: %d cases (%s)" % (g, len(lst), "; ".join(lst[:3])))
            cont = [c[source]["rim_continuation"].get("annulus_longest", 0) for c in ok
                    if c[source]["rim_continuation"].get("annulus_columns", 0) > 0]
            if cont:
                print("annulus bridged past the inflow rim in %d cases (longest %.2f mm)" % (len(cont), max(cont)))
            secs = [c[source]["measure_seconds"] for c in ok]
            print("avm measure: median %.2f s per mesh (the whole process)" % statistics.median(secs))
            failed = [c for c in sub if "errors" not in c[source]]
            for c in failed:
                print("FAILED case %d: %s" % (c["case"], c[source].get("error", "")[-200:]))


if __name__ == "__main__":
    main()
