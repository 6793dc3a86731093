#!/usr/bin/python3
"""FEBio and CalculiX on what `avm export --demo-step` writes: which files solve, FEBio's
steps and iterations, times, peak displacements, and the FEBio/CalculiX difference.

Meshes: the tests' coarse template (48 wall columns, 6 + 6 rows, 23 x 7 leaflets), the
coarse fitted fixture (Testing/Data/fe/fitted_coarse_seed7_case0.vtp, an untangled coarse
fit) and the default template (shells only: FEBio's skyline solver does not finish its
29.5k-node solid in 10 min). --quick: the coarse meshes at the small load only (minutes instead
of an hour under load). Shells: FEBio's values are its shells' mid-surface for the leaflets
(check_fe_cross_solver.febio_displacements).
Shell, and solid with one layer. Loads: the demo step at 80 mmHg (0.0107 MPa, the default) and
at 1/1000 of it (the linear range, where the two solvers are compared node by node; solids
with the same element on both sides, CalculiX C3D8 = FEBio hex8). Prints a Markdown table.

--timeout S: seconds per solver run (default 600); a run cut off is an error row.

usage: bench_fe_febio.py AVM_BINARY [FEBIO_EXECUTABLE] [--quick] [--timeout S]   (ccx on PATH; run under nice)
"""
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "Python"))
import check_fe_cross_solver as x  # noqa: E402
import fe_solvers  # noqa: E402


def main():
    quick = "--quick" in sys.argv
    if quick:
        sys.argv.remove("--quick")
    timeout = 600
    if "--timeout" in sys.argv:
        i = sys.argv.index("--timeout")
        timeout = float(sys.argv[i + 1])
        del sys.argv[i:i + 2]
    avm = sys.argv[1]
    febio = fe_solvers.executable(2)
    if not febio:
        sys.exit("FEBio not found (argument 2 or febio4 on PATH)")
    print("| mesh | form | load | FEBio | steps | iterations | FEBio s | peak FEBio mm | CalculiX | ccx s | peak ccx mm | max diff % of peak | rms % | cosine |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|", flush=True)
    x.TIMEOUT = timeout
    with tempfile.TemporaryDirectory() as tmp:
        coarse = os.path.join(tmp, "coarse.vtp")
        default = os.path.join(tmp, "default.vtp")
        subprocess.run([avm, "template", "--out", coarse, "--wall-columns", "48", "--wall-rows-below", "6",
                        "--wall-rows-above", "6", "--leaflet-u", "23", "--leaflet-v", "7"], check=True, capture_output=True)
        subprocess.run([avm, "template", "--out", default], check=True, capture_output=True)
        cases = [("coarse template", coarse, False), ("coarse template", coarse, True), ("coarse fitted", x.FIXTURE, False),
                 ("coarse fitted", x.FIXTURE, True)] + ([] if quick else [("default template", default, False)])
        for name, mesh, solid in cases:
            form = "solid (1 layer)" if solid else "shell"
            stem = os.path.join(tmp, f"{name.replace(' ', '_')}_{'solid' if solid else 'shell'}")
            extra = ["--solid", "--layers", "1"] if solid else []
            result = {}
            for load, pressure in (("80 mmHg", "0.0107"), ("80/1000 mmHg", "1.07e-5"))[1 if quick else 0:]:
                tag = f"{stem}_{'full' if pressure == '0.0107' else 'small'}"
                for ext, more in ((".feb", []), (".inp", ["--full-integration"] if solid else [])):
                    subprocess.run([avm, "export", "--mesh", mesh, "--out", tag + ext, "--demo-step", "--pressure", pressure,
                                    *extra, *more], check=True, capture_output=True)
                base = os.path.basename(tag)
                x.FAILURES.clear()
                mid = () if solid else x.leaflet_nodes(tag + ".feb")
                u_feb, t_feb, its = x.run_febio(febio, tmp, base, base, True, mid)
                log = open(tag + ".log", errors="replace").read() if os.path.exists(tag + ".log") else ""
                steps = next((l.split(":")[-1].strip() for l in log.splitlines() if "Number of time steps completed" in l), "?")
                u_ccx, t_ccx = x.run_ccx(tmp, base, base, True)
                c = x.compare(u_ccx, u_feb) if u_feb and u_ccx else None
                result[load] = (bool(u_feb), t_feb, steps, its, bool(u_ccx), t_ccx, c, peak(u_feb), peak(u_ccx))
                print_row(name, form, load, result[load])


def peak(u):
    return max((sum(v * v for v in d) ** 0.5 for d in u.values()), default=float("nan")) if u else float("nan")


def print_row(name, form, load, row):
    fok, tf, steps, its, cok, tc, c, pf, pc = row
    diff = f"{100 * c['max_diff']:.2f} | {100 * c['rms_diff']:.2f} | {c['cosine']:.3f}" if c else "- | - | -"
    print(f"| {name} | {form} | {load} | {'normal' if fok else 'error'} | {steps} | {its} | {tf:.1f} | {pf:.4g} | "
          f"{'finished' if cok else 'error'} | {tc:.1f} | {pc:.4g} | {diff} |", flush=True)


if __name__ == "__main__":
    main()
