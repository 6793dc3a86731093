#!/usr/bin/env python3
"""Summarise bench_fit_stress JSON lines (one per fit) as the tables of results/fit_stress.md.

usage: fit_stress_report.py RUN.jsonl [RUN2.jsonl ...]  (prints Markdown to stdout)
"""
import json
import statistics
import sys

BARS = [
    ("fit succeeded", lambda d: d["status"] == "ok"),
    ("no inverted quad (Verdict scaled Jacobian > 0)", lambda d: d["inverted"] == 0),
    ("no fold (corner sine about the area-weighted node normals >= 0.05)", lambda d: d["folded"] == 0),
    (">= 99 % of quads with all angles in [30, 150] deg", lambda d: d["angle_share"] >= 0.99),
    ("median aspect ratio <= 1.5 in every component", lambda d: d["aspect_worst"] <= 1.5),
    ("boundary nodes within 0.025 mm of their curves (the nearer one at a commissure)",
     lambda d: d["curve_max_mm"] <= 0.025),
    ("interior nodes within 0.01 mm of their surfaces", lambda d: d["surface_max_mm"] <= 0.01),
    ("landmarks within 0.5 mm of the annotated ones", lambda d: d["landmark_max_mm"] <= 0.5),
    ("every bar above", None),
]


def main():
    rows = []
    for path in sys.argv[1:]:
        with open(path) as f:
            rows += [json.loads(line) for line in f if line.strip()]
    made = [d for d in rows if d.get("made")]
    fams = sorted({d["family"] for d in made})
    print("| bar | " + " | ".join(f"family {f}" for f in fams) + " | all |")
    print("|---|" + "---|" * (len(fams) + 1))
    for name, test in BARS:
        cells = []
        for group in [[d for d in made if d["family"] == f] for f in fams] + [made]:
            ok = [d for d in group if d["status"] == "ok"]
            if test is None:
                n = sum(all(t(d) for _, t in BARS[1:-1]) for d in ok)
            else:
                n = sum(bool(test(d)) for d in (group if name == "fit succeeded" else ok))
            cells.append(f"{n}/{len(group)}")
        print(f"| {name} | " + " | ".join(cells) + " |")
    ok = [d for d in made if d["status"] == "ok"]
    print()
    print("| worst value | " + " | ".join(f"family {f}" for f in fams) + " |")
    print("|---|" + "---|" * len(fams))
    def worst(key, fn=max, fmt="{:.3f}"):
        return " | ".join(fmt.format(fn(d[key] for d in ok if d["family"] == f)) for f in fams)
    print("| inverted quads (most in one case) | " + worst("inverted", fmt="{}") + " |")
    print("| scaled Jacobian (smallest) | " + worst("sj_min", min) + " |")
    print("| folded quads (most in one case) | " + worst("folded", fmt="{}") + " |")
    print("| corner sine about node normals (smallest) | " + worst("fold_min", min) + " |")
    print("| share of quads with angles in [30, 150] (smallest) | " + worst("angle_share", min, "{:.4f}") + " |")
    print("| median aspect ratio, worst component (largest) | " + worst("aspect_worst") + " |")
    print("| boundary node to its curve, mm (largest) | " + worst("curve_max_mm") + " |")
    print("| interior node to its surface, mm (largest) | " + worst("surface_max_mm") + " |")
    print("| landmark to annotated, mm (largest) | " + worst("landmark_max_mm") + " |")
    print()
    t = [d["fit_seconds"] for d in ok]
    tris = [d["triangles"] for d in ok]
    print(f"Fit time (wall clock) over {len(t)} fits: median {statistics.median(t):.2f} s, max {max(t):.2f} s "
          f"(targets {min(tris)}-{max(tris)} triangles).")
    q = [d["quality_seconds"] for d in ok if "quality_seconds" in d]
    if q:
        share = [d["quality_seconds"] / d["fit_seconds"] for d in ok if "quality_seconds" in d and d["fit_seconds"] > 0]
        print(f"Of which stage 6 (from the last stage-5 report to the end): median {statistics.median(q):.2f} s, "
              f"max {max(q):.2f} s, median share of the fit {100 * statistics.median(share):.0f} %.")
    # the aspect bar against what the valve's proportions allow the template (avm_fit_reach)
    lay = [d for d in ok if "aspect_proportions" in d]
    if lay:
        fail = [d for d in lay if d["aspect_worst"] > 1.5]
        def failing(d, key):
            return any(a > 1.5 and m > 1.5 for a, m in zip(d[key], d["aspect_median"]))
        unreach = [d for d in fail if failing(d, "aspect_proportions")]
        shear = [d for d in fail if not failing(d, "aspect_proportions") and failing(d, "aspect_layout")]
        print()
        print(f"Aspect bar (avm_fit_reach): {len(fail)} of {len(lay)} fits fail it. In {len(unreach)} of them a "
              f"failing component's rows evenly spaced at the valve's proportions, as rectangles, already give a "
              f"median above 1.5 (out of the template's reach); in {len(shear)} the proportions allow it but the "
              f"fitted columns with evenly spaced rows do not (the columns' shear); in "
              f"{len(fail) - len(unreach) - len(shear)} both allow it (the fit's shortfall). Fits whose every "
              f"component's proportions allow 1.5: {sum(all(a <= 1.5 for a in d['aspect_proportions']) for d in lay)}"
              f" of {len(lay)}.")
    bs = [d for d in ok if "boundary_surface_mm" in d]
    if bs:
        off = [d for d in bs if d["surface_max_mm"] > 0.01]
        on = [d["boundary_surface_mm"] for d in bs if d["surface_max_mm"] <= 0.01]
        text = (f"Surface bar: {len(off)} of {len(bs)} fits have an interior node more than 0.01 mm off its surface")
        if off:
            text += (f"; their annotated curves lie up to {max(d['boundary_surface_mm'] for d in off):.3f} mm from the "
                     f"surfaces (median {statistics.median([d['boundary_surface_mm'] for d in off]):.3f})")
        if on:
            text += (f"; in the fits that meet it the curves lie up to {max(on):.3f} mm from the surfaces (median "
                     f"{statistics.median(on):.3f})")
        print(text + ".")
    hd = [d for d in ok if d.get("hausdorff_mm", -1) >= 0 and "hausdorff_covered_mm" in d]
    if hd:
        print()
        print("| noise-free Hausdorff, mm | " + " | ".join(f"family {f}" for f in fams) + " |")
        print("|---|" + "---|" * len(fams))
        for key, label in [("hausdorff_mm", "two-sided, nodes and target vertices (largest)"),
                           ("hausdorff_covered_mm", "over the part the template covers: interior nodes and target "
                                                    "vertices inside the fitted patch (largest)"),
                           ("boundary_surface_mm", "boundary nodes on their curves to the surface (largest)"),
                           ("target_beyond_mm", "target vertices beyond the fitted patch's boundary (largest)")]:
            print(f"| {label} | " + " | ".join(
                f"{max(d[key] for d in hd if d['family'] == f):.3f}" for f in fams) + " |")
        print(f"| fits with the two-sided distance <= 0.5 | " + " | ".join(
            f"{sum(d['hausdorff_mm'] <= 0.5 for d in hd if d['family'] == f)}/{sum(d['family'] == f for d in hd)}"
            for f in fams) + " |")
        print(f"| fits with the covered distance <= 0.5 | " + " | ".join(
            f"{sum(d['hausdorff_covered_mm'] <= 0.5 for d in hd if d['family'] == f)}/{sum(d['family'] == f for d in hd)}"
            for f in fams) + " |")
    # where the failures sit: by hinge-to-rim height
    print()
    print("| hinge to inflow rim | fits | no fold | angles >= 99 % |")
    print("|---|---|---|---|")
    for lo, hi, label in [(0, 0.01, "0 (on the rim)"), (0.01, 2, "0-2 mm"), (2, 5, "2-5 mm"), (5, 10.01, "5-10 mm")]:
        g = [d for d in ok if lo <= d["hinge_to_rim_mm"] < hi]
        if g:
            print(f"| {label} | {len(g)} | {sum(d['folded'] == 0 for d in g)} | "
                  f"{sum(d['angle_share'] >= 0.99 for d in g)} |")


if __name__ == "__main__":
    main()
