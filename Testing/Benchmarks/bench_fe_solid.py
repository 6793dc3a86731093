#!/usr/bin/python3
"""Solid (hex8) export against the bars of avm_fe.h's "Contract": export time, largest move of a
fitted surface node, thinning distribution, smallest scaled Jacobian at the solvers' points (2x2x2
Gauss points, corners, centre; recomputed here with numpy from the .vtu) and Verdict's.

Meshes: the default template (timed over --repeat runs) and the fits of a cohort of each family:
  avm synth --family F --count N --seed S --no-ct --out DIR
  avm fit --case DIR/case_XXXX --out fit.vtp                 (default template, 9837 nodes)
  avm export --mesh fit.vtp --out shell.vtu                  (shell: keeps the fitted nodes; the
                                                              fit's guarantees are judged on it)
  avm export --mesh fit.vtp --solid --layers 2 --out solid.vtu  (timed)
(--also NAME=MESH adds other quad meshes, e.g. the fitted mesh `avm demo` writes; --stress N adds the
stress cohort of bench_fit_stress, N cases per family, fitted and written by bench_fe_stress_fits.)
Every written solid is also exported as .feb and must pass FEBio's initialisation (fe_solvers.py:
its Jacobian check at the integration points) when febio4 is found (--febio, else PATH).
Writes results/fe_solid_raw.json and the section between the bench markers of results/fe.md.

usage: bench_fe_solid.py AVM_BINARY WORK_DIR [--count 5] [--seed 7] [--repeat 5] [--also NAME=MESH]
                         [--stress N [--stress-fits BIN]] [--febio FEBIO]
"""
import argparse
import datetime
import json
import os
import re
import resource
import subprocess
import sys
import time

import meshio
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "Python"))
import fe_solvers  # noqa: E402
from check_fe_solid_fits import solver_jacobian  # noqa: E402
from fit_guarantees import broken_guarantees  # noqa: E402

BEGIN, END = "<!-- bench_fe_solid.py: begin -->", "<!-- bench_fe_solid.py: end -->"


CPU = {"last": 0.0}


def sh(*args):
    """Runs a command; returns it and its wall seconds (its CPU seconds, user + system, in CPU["last"]:
    on a loaded machine the wall time measures the load, the CPU time the work)."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    p = subprocess.run([str(a) for a in args], capture_output=True, text=True)
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU["last"] = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return p, time.monotonic() - t0


def load():
    return open("/proc/loadavg").read().split()[:3]


FEBIO = {"exe": None}


def export_solid(avm, mesh, work, tag):
    """One mesh: guarantees (from its shell), solid export time and the bars."""
    shell, solid = os.path.join(work, f"{tag}_shell.vtu"), os.path.join(work, f"{tag}_solid.vtu")
    row = {"mesh": tag}
    p, _ = sh(avm, "export", "--mesh", mesh, "--out", shell)
    if p.returncode == 0:
        m = meshio.read(shell)
        row["broken"] = broken_guarantees(m.points, np.concatenate([b.data for b in m.cells]),
                                          np.concatenate(m.cell_data["ComponentId"]))
    p, secs = sh(avm, "export", "--mesh", mesh, "--solid", "--layers", "2", "--out", solid)
    row.update(written=p.returncode == 0, export_s=round(secs, 3), export_cpu_s=round(CPU["last"], 3))
    if p.returncode != 0:
        row["refusal"] = re.sub(r"^avm export: error: \S+: ", "", p.stderr.strip())[:220]
        return row
    m = meshio.read(solid)
    hexes = np.concatenate([b.data for b in m.cells])
    comp = np.concatenate(m.cell_data["ComponentId"])
    nv = len(m.points) // 3
    node_comp = np.zeros(len(m.points), int)
    node_comp[hexes.ravel()] = np.repeat(comp, 8)
    frac = m.point_data["OffsetThickness"][:nv] / np.where(node_comp[:nv] == 0, 1.8, 0.4)
    shift = m.point_data["SurfaceShift"][:nv]
    row.update(nodes=nv, hexes=len(hexes), max_move_mm=float(shift.max()), moved=int(np.count_nonzero(shift > 0)),
               thinned=int(np.count_nonzero(frac < 1 - 1e-9)), below_80=int(np.count_nonzero(frac < 0.8)),
               below_50=int(np.count_nonzero(frac < 0.5)), min_fraction=float(frac.min()),
               solver_sj_min=float(solver_jacobian(m.points, hexes).min()),
               verdict_sj_min=float(np.concatenate(m.cell_data["ScaledJacobian"]).min()))
    if FEBIO["exe"]:
        feb = os.path.join(work, f"{tag}_solid.feb")
        p, _ = sh(avm, "export", "--mesh", mesh, "--solid", "--layers", "2", "--out", feb)
        ok, why = fe_solvers.initialises(FEBIO["exe"], feb) if p.returncode == 0 else (False, p.stderr[-200:])
        row.update(febio_init=ok, febio_message=why[:200])
        os.remove(feb) if os.path.exists(feb) else None
    return row


def fmt_row(r):
    ok = "meets" if not r.get("broken") else "breaks: " + "; ".join(r["broken"])
    if not r["written"]:
        return (f"| {r['mesh']} | {ok} | refused | {r['export_s']:.2f} ({r['export_cpu_s']:.2f}) | - | - | - | - | - | "
                f"{r['refusal']} |")
    dist = f"{r['thinned']} / {r['below_80']} / {r['below_50']} of {r['nodes']}; min {100 * r['min_fraction']:.0f}%"
    febio = "-" if "febio_init" not in r else "passes" if r["febio_init"] else "REFUSED: " + r["febio_message"]
    return (f"| {r['mesh']} | {ok} | written | {r['export_s']:.2f} ({r['export_cpu_s']:.2f}) | {r['max_move_mm']:.4f} ({r['moved']} nodes) | {dist} | "
            f"{r['solver_sj_min']:.4f} | {r['verdict_sj_min']:.4f} | {febio} | |")


def write_md(path, meta, rows):
    lines = [BEGIN, "# Solid FE export: the offset's contract (issue 17 part 4, issue 20 part 3)", "",
             f"Produced by `Testing/Benchmarks/bench_fe_solid.py` from {meta['start']} to {meta['end']} UTC; binary built "
             f"from commit {meta['commit']}; machine: 2 cores, load average {' '.join(meta['load_start'])} at the start, "
             f"{' '.join(meta['load_end'])} at the end (other engineers' builds and tests ran). Raw rows: "
             "`results/fe_solid_raw.json`.", "",
             f"Default template solid (9837 nodes, 18864 hexes, 2 layers), {len(meta['template_s'])} runs: "
             f"wall {', '.join(f'{t:.2f}' for t in meta['template_s'])} s, CPU (user + system) "
             f"{', '.join(f'{t:.2f}' for t in meta['template_cpu_s'])} s, each a whole `avm export --solid` run "
             "(reading the .vtp, the offset, the checks, writing the .vtu; bar: <= 2 s).", "",
             (f"Cohorts: `avm synth --family F --count {meta['count']} --seed {meta['seed']} --no-ct` (100k triangles), "
              "fitted with `avm fit` (default template). " if meta['count'] else "") +
             "Solids: `avm export --solid --layers 2` (wall 1.8 mm "
             "outward from the lumen, leaflets 0.4 mm centred). \"Fit\": the fit's guarantees (no inverted or folded "
             "quad, >= 99 % of quads with corner angles in [30, 150] deg, median aspect <= 1.5 per component) judged on "
             "the fitted nodes. Thinning: nodes below 100 % / 80 % / 50 % of nominal, and the thinnest. Solver points: "
             "scaled Jacobian at the 2x2x2 Gauss points, corners and centre, recomputed with numpy from the .vtu. "
             "FEBio init: the solid's .feb read and initialised by FEBio 4 (fe_solvers.py, time_steps 0: its Jacobian "
             "check at the integration points, no solve).", "",
             meta.get("stress_text", ""), "",
             "| mesh | fit | solid | export s wall (CPU) | largest surface move mm | thinned (<100% / <80% / <50%) | solver points SJ min | Verdict SJ min | FEBio init | refusal |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    lines += [fmt_row(r) for r in rows]
    valid = [r for r in rows if not r.get("broken")]
    written = [r for r in rows if r["written"]]
    febio = [r for r in written if "febio_init" in r]
    lines += ["", f"{len(rows)} meshes: {len(valid)} meet the fit's guarantees, {len(written)} solids written "
              f"({sum(1 for r in valid if r['written'])} of the {len(valid)} valid), "
              f"{len(rows) - len(written)} refused with the cell named; FEBio initialises "
              f"{sum(1 for r in febio if r['febio_init'])} of the {len(febio)} written solids it was given.", END]
    text = open(path).read() if os.path.exists(path) else ""
    if BEGIN in text and END in text:
        text = text[: text.index(BEGIN)] + "\n".join(lines) + text[text.index(END) + len(END):]
    else:
        text = "\n".join(lines) + "\n\n" + text
    with open(path, "w") as f:
        f.write(text)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("avm")
    ap.add_argument("work")
    ap.add_argument("--count", type=int, default=5)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--also", action="append", default=[])
    ap.add_argument("--results", default=os.path.join(HERE, "results", "fe.md"))
    ap.add_argument("--stress", type=int, default=0)
    ap.add_argument("--stress-fits", default=None)
    ap.add_argument("--febio", default=None)
    a = ap.parse_args()
    FEBIO["exe"] = a.febio or fe_solvers.executable()
    os.makedirs(a.work, exist_ok=True)
    commit = subprocess.run(["git", "-C", HERE, "describe", "--always", "--dirty"], capture_output=True, text=True).stdout.strip()
    meta = {"start": datetime.datetime.utcnow().strftime("%Y-%m-%d %H:%M"), "load_start": load(), "commit": commit,
            "count": a.count, "seed": a.seed, "template_s": []}
    tpl = os.path.join(a.work, "template.vtp")
    sh(a.avm, "template", "--out", tpl)
    for _ in range(a.repeat):
        p, secs = sh(a.avm, "export", "--mesh", tpl, "--solid", "--layers", "2", "--out", os.path.join(a.work, "tpl.vtu"))
        meta["template_s"].append(round(secs, 3) if p.returncode == 0 else float("nan"))
        meta.setdefault("template_cpu_s", []).append(round(CPU["last"], 3))
    rows = [export_solid(a.avm, tpl, a.work, "template")]
    rows[0]["mesh"] = "default template"
    print(json.dumps(rows[0]), flush=True)
    for family in ((1, 2) if a.count else ()):
        cohort = os.path.join(a.work, f"family{family}")
        p, _ = sh(a.avm, "synth", "--family", family, "--count", a.count, "--seed", a.seed, "--no-ct", "--out", cohort)
        if p.returncode != 0:
            sys.exit(f"synth failed: {p.stderr}")
        for i in range(a.count):
            case = os.path.join(cohort, f"case_{i:04d}")
            fit = os.path.join(case, "fit.vtp")
            tag = f"family {family} case {i}"
            p, fit_s = sh(a.avm, "fit", "--case", case, "--out", fit, "--quiet")
            if p.returncode != 0:
                rows.append({"mesh": tag, "written": False, "export_s": 0.0, "export_cpu_s": 0.0,
                             "refusal": "fit failed: " + p.stderr.strip()[-150:]})
                continue
            row = export_solid(a.avm, fit, case, f"f{family}_{i}")
            row.update(mesh=tag, fit_s=round(fit_s, 2))
            if "not a valid FE surface" in p.stderr:
                row.setdefault("broken", []).append("the fit says: not a valid FE surface")
            rows.append(row)
            print(json.dumps(row), flush=True)
    if a.stress:
        helper = a.stress_fits or os.path.join(os.path.dirname(os.path.abspath(a.avm)), "bench_fe_stress_fits")
        folder = os.path.join(a.work, "stress")
        os.makedirs(folder, exist_ok=True)
        p, secs = sh(helper, folder, a.stress)
        meta["stress_text"] = (f"Stress cohort: `bench_fe_stress_fits DIR {a.stress}` (fit_stress_cases.h, bench_fit_stress's "
                               f"cases 0-{a.stress - 1} of each family, 20k triangles, 0.1 mm noise), fitted with the default "
                               f"template in {secs:.0f} s; rows \"stress F/i\".")
        for line in p.stdout.splitlines():
            c = json.loads(line)
            tag = f"stress {c['family']}/{c['case']}"
            if not c.get("mesh"):
                rows.append({"mesh": tag, "written": False, "export_s": 0.0, "export_cpu_s": 0.0,
                             "refusal": f"fit {c.get('fit', 'not made')}"})
                continue
            row = export_solid(a.avm, c["mesh"], folder, f"s{c['family']}_{c['case']}")
            row.update(mesh=tag, fit_s=c["fit_seconds"], fit_bars=c["fit_bars"])
            if not c["fit_bars"]:
                row.setdefault("broken", []).append(
                    f"the fit's bars (fsc_measure: {c['folded']} folded, {100 * c['angle_share']:.2f}% in [30, 150], "
                    f"worst aspect median {c['aspect_worst']:.3f})")
            rows.append(row)
            print(json.dumps(row), flush=True)
    for item in a.also:
        name, mesh = item.split("=", 1)
        row = export_solid(a.avm, mesh, a.work, name)
        row["mesh"] = name
        rows.append(row)
        print(json.dumps(row), flush=True)
    meta.update(end=datetime.datetime.utcnow().strftime("%H:%M"), load_end=load())
    raw = os.path.join(os.path.dirname(a.results), "fe_solid_raw.json")
    with open(raw, "w") as f:
        json.dump({"meta": meta, "rows": rows}, f, indent=1)
    write_md(a.results, meta, rows)


if __name__ == "__main__":
    main()
