#!/usr/bin/python3
"""CT to mesh on CTs the networks never saw: other storage orders, other fields of view (a case's CT
embedded in a synthetic chest up to 512 x 512 x 300 voxels), another valve family.

  /usr/bin/python3 Testing/Benchmarks/bench_generalisation.py --avm build/bin/avm \
      --family 1=WORK1 [--family 2=WORK2] --model shipped=OLD/avm_unetdisp.onnx --model new=Resources/Models/avm_unetdisp.onnx \
      [--model cli=default] \
      [--cases 8] [--variants stored,LPI,PIR,oblique15,fov80,fov180,chest] [--out results/generalisation.md]

A model given as NAME=default runs `avm infer` without --model (the CLI chooses, by the CT's size,
between the default model and the any-field-of-view one).
WORKn holds cohort/ (an `avm synth` cohort with CTs) and gt/case_XXXX.vtk (`avm fit` of the case's
surfaces: the ground truth, as prepare_data.py makes it). The first --cases cases: of family 1's
test split, of any other family (never trained on) all its cases. For every model,
case and variant: `avm infer --timings --save-crop` (a fresh process; peak RSS by wait4), then
`avm evaluate` against the ground truth; the localiser's error is the distance of the crop centre
from the ground truth's bounding-box centre. Variants:
  stored     the CT as generated (LPS order)
  LPI, PIR   the same voxels stored superior-to-inferior / with the axes permuted and flipped
  oblique15  resampled once (trilinear) onto a grid rotated 15 deg that covers the whole CT
  fov80      the CT cut to an 80 mm cube holding the valve (random offset up to 10 mm)
  fov180     the CT embedded in a synthetic chest (Resources/Training/avm_chest.py), 180 x 180 x 160 mm
  chest      the same, a whole chest: 350 x 350 x 250 mm, 512 x 512 x 300 voxels
  truecentre the CT as stored with the crop centred on the ground truth's centre (--centre): the
             shape network alone, without the localiser's error
The chest's draws are seeded by case, so every model sees the same CTs. Raw rows go to --raw (JSON);
--report-only rewrites --out from them without running anything.
"""
import argparse, json, os, platform, sys, tempfile, time
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "Resources", "Training"))
sys.path.insert(0, os.path.join(HERE, "..", "Python"))
import avm_net_common as C  # noqa: E402
import avm_chest  # noqa: E402
from ct_storage import permuted, resampled, rotation, save_nifti  # noqa: E402
from bench_common import (LANDMARKS, REGIONS, ct_cases, evaluate_prediction, landmark_medians,  # noqa: E402
                          region_medians, report_tail, run_start, run_waited, summary)


def chest_ct(vol, m, centre, axis, size, dims, rng, noise_sd=20.0):
    """The case's CT embedded in a synthetic chest: an LPS-ordered grid of `dims` voxels over `size`
    mm holding the valve centre at least 25 mm inside, int16, with its LPS matrix."""
    size = np.asarray(size, dtype=np.float64)
    sp = size / np.asarray(dims)
    margin = np.minimum(25.0, size / 2 - 5)
    c = np.asarray(centre) - rng.uniform(-(size / 2 - margin), size / 2 - margin)
    mm = np.eye(4)
    mm[:3, :3] = np.diag(sp)
    mm[:3, 3] = c - sp * (np.asarray(dims) - 1) / 2
    blood = float(np.percentile(vol, 90))
    scene = avm_chest.ChestScene.random(rng, centre, axis, blood)
    blo, bhi = C.cell_box(m, vol.shape)
    minv = np.linalg.inv(m[:3, :3])
    out = np.empty(tuple(dims), dtype=np.int16)
    I, J = np.meshgrid(np.arange(dims[0]), np.arange(dims[1]), indexing="ij")
    for k in range(dims[2]):
        p = np.stack([mm[0, 0] * I + mm[0, 3], mm[1, 1] * J + mm[1, 3], np.full(I.shape, mm[2, 2] * k + mm[2, 3])], -1)
        hu = scene.hu(p) + rng.normal(0, noise_sd, I.shape)
        if blo[2] <= p[0, 0, 2] <= bhi[2]:
            w = avm_chest.embed_weight(p, blo, bhi)
            sel = w > 0
            if np.any(sel):
                ijk = (p[sel] - m[:3, 3]) @ minv.T
                case = C.trilinear(vol, ijk, C.HU_OUTSIDE)
                hu[sel] = w[sel] * case + (1 - w[sel]) * hu[sel]
        out[:, :, k] = np.clip(np.round(hu), -1024, 3071).astype(np.int16)
    return out, mm


def make_variant(name, vol, m, centre, axis, rng, path):
    if name == "stored":
        return save_nifti(path, vol, m)
    if name == "LPI":
        return save_nifti(path, *permuted(vol, m, (0, 1, 2), (0, 0, 1)))
    if name == "PIR":
        return save_nifti(path, *permuted(vol, m, (1, 2, 0), (0, 1, 1)))
    if name == "oblique15":
        return save_nifti(path, *resampled(vol, m, rotation([0.3, -0.5, 0.8], 15.0), cover=True))
    if name == "fov80":
        c = np.asarray(centre) + rng.uniform(-10, 10, 3)
        lo = np.floor(np.linalg.solve(m[:3, :3], c - 40 - m[:3, 3])).astype(int)
        hi = np.ceil(np.linalg.solve(m[:3, :3], c + 40 - m[:3, 3])).astype(int)
        lo, hi = np.clip(lo, 0, np.array(vol.shape) - 1), np.clip(hi, 0, np.array(vol.shape) - 1)
        mm = m.copy()
        mm[:3, 3] = m[:3, :3] @ lo + m[:3, 3]
        return save_nifti(path, vol[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1, lo[2]:hi[2] + 1], mm)
    if name == "fov180":
        return save_nifti(path, *chest_ct(vol, m, centre, axis, (180, 180, 160), (256, 256, 192), rng))
    if name == "chest":
        return save_nifti(path, *chest_ct(vol, m, centre, axis, (350, 350, 250), (512, 512, 300), rng))
    raise ValueError(name)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--avm", required=True)
    ap.add_argument("--family", action="append", default=[], help="N=WORK")
    ap.add_argument("--model", action="append", default=[],
                    help="NAME=path.onnx or NAME=path.onnx@AVM (that model run by another avm binary)")
    ap.add_argument("--cases", type=int, default=8)
    ap.add_argument("--variants", default="stored,LPI,PIR,oblique15,fov80,fov180,chest")
    ap.add_argument("--chest-cases", type=int, default=0, help="fov180 and chest on the first N cases only (0: all)")
    ap.add_argument("--variants-family2", default="", help="variants for family 2 (default: the same)")
    ap.add_argument("--out", default=os.path.join(HERE, "results", "generalisation.md"))
    ap.add_argument("--raw", default=os.path.join(HERE, "results", "generalisation_raw.json"))
    ap.add_argument("--keep-raw", action="store_true", help="add to --raw's rows (skipping runs already in it); "
                    "the report covers them all")
    ap.add_argument("--notes", default="", help="a Markdown file appended under Notes")
    ap.add_argument("--report-only", action="store_true", help="rewrite --out from --raw's rows (no run; --family and "
                    "--model are then optional)")
    a = ap.parse_args()
    if not a.report_only and (not a.family or not a.model):
        ap.error("--family and --model are required (unless --report-only)")
    if a.report_only:
        a.family, a.model, a.keep_raw = [], [], True
    fams = [f.split("=", 1) for f in a.family]
    models = [mm.split("=", 1) for mm in a.model]
    variants = a.variants.split(",")
    tmp = tempfile.mkdtemp(prefix="avm_bench_gen_")
    load_start, t_start, commit = run_start()
    rows = json.load(open(a.raw)) if a.keep_raw and os.path.exists(a.raw) else []
    done = {(r["family"], r["case"], r["variant"], r["model"]) for r in rows}
    for fam, work in fams:
        cohort = os.path.join(work, "cohort")
        cases = ct_cases(fam, work, a.cases)
        fv = a.variants_family2.split(",") if (fam == "2" and a.variants_family2) else variants
        for case in cases:
            vol, m = C.read_ct_lps(os.path.join(cohort, case, "ct.nii.gz"))
            vol = np.round(vol).astype(np.int16)
            gtp = os.path.join(work, "gt", case + ".vtk")
            gtn = C.read_vtk_points(gtp)
            centre = 0.5 * (gtn.min(0) + gtn.max(0))
            truth = json.load(open(os.path.join(cohort, case, "truth.json")))
            axis = np.array(truth["pose"]["rotation"])[:, 2] if "pose" in truth else np.array([0, 0, 1.0])
            for var in fv:
                if var in ("fov180", "chest") and a.chest_cases and cases.index(case) >= a.chest_cases:
                    continue
                if all((fam, case, var, n) in done for n, _ in models):
                    continue
                rng = np.random.default_rng([int(fam), int(case.split("_")[1]), sum(map(ord, var))])
                ct = make_variant("stored" if var == "truecentre" else var, vol, m, centre, axis, rng,
                                  os.path.join(tmp, "ct_%s.nii" % var))
                extra = ["--centre", "%.6f,%.6f,%.6f" % tuple(centre)] if var == "truecentre" else []
                for name, model in models:
                    model, avm = (model.split("@", 1) + [a.avm])[:2]
                    pred = os.path.join(tmp, "pred.vtk")
                    crop = os.path.join(tmp, "crop.raw")
                    by_model = [] if model == "default" else ["--model", model]  # default: the CLI's own choice
                    code, out, err, rss, cpu = run_waited([avm, "infer", "--ct", ct] + by_model + ["--out", pred,
                                                         "--timings", "--save-crop", crop] + extra)
                    row = dict(family=fam, case=case, variant=var, model=name, ok=code == 0, rss_mb=rss)
                    if code == 0:
                        tm = json.loads(out.strip().splitlines()[-1])
                        c = np.array(json.load(open(crop + ".json"))["centre_lps_mm"])
                        row.update(total_s=tm["total_s"], cpu_s=cpu, localise_s=tm.get("localise_s"), localiser=tm.get("localiser"),
                                   centre_err=float(np.linalg.norm(c - centre)),
                                   node_dist=float(np.linalg.norm(C.read_vtk_points(pred) - gtn, axis=1).mean()))
                        row.update(evaluate_prediction(a.avm, pred, gtp, tmp))
                    else:
                        row["error"] = err.strip()[-300:]
                    rows.append(row)
                    print("family %s %s %-9s %-8s %s" % (fam, case, var, name,
                          ("APPD %.3f centre %.2f mm  %.2f s  %.0f MB" % (row["whole_appd"], row["centre_err"],
                           row["total_s"], rss)) if code == 0 else "FAILED " + row["error"]), flush=True)
                os.remove(ct)
            with open(a.raw, "w") as f:
                json.dump(rows, f, indent=0)
    fams_all = sorted({r["family"] for r in rows})
    models_all = models + [(n, "(from --raw)") for n in sorted({r["model"] for r in rows}) if n not in dict(models)]
    write_report(a, rows, [(f, dict(fams).get(f, "(from --raw)")) for f in fams_all], models_all, variants, commit,
                 t_start, load_start)


def write_report(a, rows, fams, models, variants, commit, t_start, load_start):
    L = ["# Generalisation: CT to mesh on CTs the networks never saw\n",
         "Run %s to %s on %s (%d cores), commit %s, by Testing/Benchmarks/bench_generalisation.py. Load average "
         "(1, 5, 15 min) at the start %s, at the end %s (shared machine). Models: %s. Families: %s.\n"
         % (t_start, time.strftime("%H:%M UTC", time.gmtime()), platform.node(), os.cpu_count(), commit,
            ", ".join("%.1f" % v for v in load_start), ", ".join("%.1f" % v for v in os.getloadavg()),
            "; ".join("%s = `%s`" % (n, p) for n, p in models),
            "; ".join("%s = %s" % (f, w) for f, w in fams)),
         "Ground truth: `avm fit` of each case's own surfaces. Centre error: the localised crop centre against the "
         "ground truth's bounding-box centre. Medians over cases (mean in brackets); a failed run counts as missing "
         "and is listed.\n",
         "## Whole valve and localiser, per family, variant and model\n",
         "| family | variant | model | cases | whole APPD | Chamfer | Hausdorff | mean node dist | centre error | "
         "landmarks (mean of 6) | CT to mesh (s) | peak RSS (MB) |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for fam, _ in fams:
        for var in variants + [v for v in (a.variants_family2.split(",") if a.variants_family2 else []) if v not in variants]:
            for name, _ in models:
                rs = [r for r in rows if r["family"] == fam and r["variant"] == var and r["model"] == name]
                if not rs:
                    continue
                ok = [r for r in rs if r["ok"]]
                for r in ok:
                    r["lm_mean"] = float(np.mean([r["lm_" + lm] for lm in LANDMARKS]))
                def f(key):
                    s = summary(ok, key)
                    return "%.2f (%.2f)" % (s[0], s[1]) if s else "-"
                L.append("| %s | %s | %s | %d%s | %s | %s | %s | %s | %s | %s | %s | %s |"
                         % (fam, var, name, len(ok), "" if len(ok) == len(rs) else " (%d failed)" % (len(rs) - len(ok)),
                            f("whole_appd"), f("whole_chamfer"), f("whole_hausdorff"), f("node_dist"), f("centre_err"),
                            f("lm_mean"), f("total_s"), "%.0f" % max(r["rss_mb"] for r in rs)))
    L += ["\n## Per region (APPD / Chamfer / Hausdorff, medians), variant `stored`\n",
          "| family | model | " + " | ".join(REGIONS) + " |", "|---|---|" + "---|" * len(REGIONS)]
    for fam, _ in fams:
        for name, _ in models:
            ok = [r for r in rows if r["family"] == fam and r["variant"] == "stored" and r["model"] == name and r["ok"]]
            if ok:
                L.append("| %s | %s | %s |" % (fam, name, region_medians(ok)))
    L += ["\n## Landmark errors (mm, medians), variant `stored`\n",
          "| family | model | " + " | ".join(LANDMARKS) + " |", "|---|---|" + "---|" * len(LANDMARKS)]
    for fam, _ in fams:
        for name, _ in models:
            ok = [r for r in rows if r["family"] == fam and r["variant"] == "stored" and r["model"] == name and r["ok"]]
            if ok:
                L.append("| %s | %s | %s |" % (fam, name, landmark_medians(ok)))
    L += report_tail(rows, "model", a.notes)
    with open(a.out, "w") as f:
        f.write("\n".join(L) + "\n")
    print("\n".join(L))


if __name__ == "__main__":
    main()
