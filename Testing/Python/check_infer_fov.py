#!/usr/bin/python3
"""`avm infer` without --model finds the valve in a CT larger than its default localiser was trained on.

  /usr/bin/python3 check_infer_fov.py AVM_BINARY

One `avm synth` case (a seed no shipped model was trained on) is fitted (`avm fit`: the ground truth,
whose bounding-box centre is the valve centre, as in the benchmarks) and its CT, about 100 mm wide,
is embedded in a synthetic chest of 180 x 180 x 160 mm (Resources/Training/avm_chest.py, as the
generalisation benchmark's fov180 variant, seeded). Checks:
  - on the 100 mm CT the default model's own whole-CT localiser runs, and says why;
  - on the 180 mm CT the CLI switches to the any-field-of-view model (its progress line says so,
    naming the training field of view from the default model's sidecar) and the crop centre
    (--save-crop's JSON) is within CENTRE_TOL_MM of the ground truth's centre;
  - with --model naming the default model, no switch happens (the caller's choice is kept).
About 30 s of CPU (synth, fit, the chest, three inferences).
"""
import json, os, shutil, sys, tempfile
import numpy as np

import infer_check_common as common  # noqa: E402  (puts Resources/Training on sys.path)
import avm_net_common as C  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "Benchmarks"))
import bench_generalisation as bench  # noqa: E402

CENTRE_TOL_MM = 2.0
CHECKS = common.Checks(sys.argv[1])
check, run = CHECKS.check, CHECKS.run
MODELS = os.path.join(HERE, "..", "..", "Resources", "Models")


def infer(d, ct, tag, extra=()):
    out, raw = os.path.join(d, tag + ".vtk"), os.path.join(d, tag + ".raw")
    r = run("infer", "--ct", ct, "--out", out, "--save-crop", raw, *extra)
    check(r.returncode == 0, "avm infer on the %s CT runs%s" % (tag, "" if r.returncode == 0 else ": " + r.stderr[-300:]))
    if r.returncode != 0:
        return None, ""
    line = [s for s in r.stderr.splitlines() if s.startswith("avm infer: localiser:")]
    check(len(line) == 1, "%s: one progress line names the localiser: %r" % (tag, line))
    return np.array(json.load(open(raw + ".json"))["centre_lps_mm"]), (line[0] if line else "")


def main():
    d = tempfile.mkdtemp(prefix="avm_fov_check_")
    try:
        r = run("synth", "--count", "1", "--seed", "29", "--out", os.path.join(d, "cohort"))
        check(r.returncode == 0, "avm synth writes one case" + ("" if r.returncode == 0 else ": " + r.stderr[-200:]))
        case = os.path.join(d, "cohort", "case_0000")
        r = run("fit", "--case", case, "--out", os.path.join(d, "gt.vtk"), "--quiet")
        check(r.returncode == 0, "avm fit of the case (ground truth)" + ("" if r.returncode == 0 else ": " + r.stderr[-200:]))
        if CHECKS.failed:
            return
        nodes = C.read_vtk_points(os.path.join(d, "gt.vtk"))
        truth = 0.5 * (nodes.min(0) + nodes.max(0))
        vol, m = C.read_ct_lps(os.path.join(case, "ct.nii.gz"))
        side = json.load(open(os.path.join(MODELS, "avm_unetdisp.json")))
        trained = max(side["training_data"]["field_of_view_mm"]["max"])

        c, line = infer(d, os.path.join(case, "ct.nii.gz"), "stored")
        if c is not None:
            check("whole-CT" in line and "within" in line, "100 mm CT: the default localiser runs: " + line)

        truth_json = json.load(open(os.path.join(case, "truth.json")))
        axis = np.array(truth_json["pose"]["rotation"])[:, 2]  # the root axis: the chest's LVOT and aorta follow it
        rng = np.random.default_rng(29)
        big = bench.make_variant("fov180", np.round(vol).astype(np.int16), m, truth, axis, rng,
                                 os.path.join(d, "fov180.nii.gz"))
        c, line = infer(d, big, "fov180")
        if c is not None:
            check("coarse + windowed" in line and ("%.0f mm" % trained) in line,
                  "180 mm CT: the any-field-of-view localiser runs, the reason names the training CTs' %.0f mm: %s"
                  % (trained, line))
            err = float(np.linalg.norm(c - truth))
            check(err <= CENTRE_TOL_MM, "180 mm CT: crop centre %.2f mm from the ground truth's centre (<= %g)"
                  % (err, CENTRE_TOL_MM))
        c, line = infer(d, big, "fov180_model", ("--model", os.path.join(MODELS, "avm_unetdisp.onnx")))
        if c is not None:
            check("the model's" in line, "180 mm CT with --model: the named model's localiser is kept: " + line)
    finally:
        shutil.rmtree(d, ignore_errors=True)
    CHECKS.finish()


if __name__ == "__main__":
    main()
