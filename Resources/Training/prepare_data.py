#!/usr/bin/python3
"""Rebuild the UNet-Disp training data in one command (never committed; goes to a work dir).

  /usr/bin/python3 Resources/Training/prepare_data.py --avm build/bin/avm --work /path/to/work

Steps (each skipped when its output already exists, so an interrupted run resumes):
  1. `avm synth --count 172 --seed 1` -> WORK/cohort (the paper's 121/19/32 split, cohort.json);
     --family 2 --count N --seed S: a cohort of the second valve family (same split proportions)
  2. `avm fit` on every case (--jobs parallel) -> WORK/gt/case_XXXX.vtk: the fitted quad meshes
     are the ground truth, as in the paper (same template nodes in every case)
  3. per case, WORK/npy/case_XXXX.npz with
       loc     the whole CT resampled to LOC^3 over its LPS cell box, intensity-normalised (localiser input)
       loc_c   the valve centre in the localiser's normalised coordinates [-1, 1]^3 (its target)
       centre  the valve centre in LPS mm (bounding-box centre of the ground-truth nodes)
       crops   K crops CROP^3 at SPACING mm, axis-aligned in LPS, centred on centre + jitter_k
               (jitter 0 for k=0, uniform +-JITTER mm otherwise: simulates localisation error)
       nodes   the ground-truth nodes in each crop's normalised coordinates (K, N, 3)
     The crop/normalisation conventions are in avm_net_common.py and mirrored in C (avm_infer.c).
"""
import argparse, json, os, subprocess, sys
from concurrent.futures import ThreadPoolExecutor
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import avm_net_common as C


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--avm", required=True, help="path to the avm executable")
    ap.add_argument("--work", required=True, help="work directory (created)")
    ap.add_argument("--count", type=int, default=172)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--family", type=int, default=1, choices=(1, 2), help="avm synth --family (2: the second valve model)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--crops-per-train-case", type=int, default=4)
    ap.add_argument("--jitter-mm", type=float, default=4.0)
    ap.add_argument("--partial", action="store_true",
                    help="development: no synth/fit, only cases already fitted (split from truth.json)")
    a = ap.parse_args()
    work = os.path.abspath(a.work)
    cohort = os.path.join(work, "cohort")
    os.makedirs(work, exist_ok=True)
    gt = os.path.join(work, "gt"); os.makedirs(gt, exist_ok=True)
    if a.partial:
        cases = sorted(f[:-4] for f in os.listdir(gt) if f.startswith("case_") and f.endswith(".vtk") and ".tmp" not in f)
    else:
        if not os.path.exists(os.path.join(cohort, "cohort.json")):
            subprocess.run([a.avm, "synth", "--count", str(a.count), "--seed", str(a.seed), "--family", str(a.family),
                            "--out", cohort], check=True)
        cases = sorted(d for d in os.listdir(cohort) if d.startswith("case_"))
    split = {c: json.load(open(os.path.join(cohort, c, "truth.json")))["split"] for c in cases}

    def fit(case):
        out = os.path.join(gt, case + ".vtk")
        if os.path.exists(out):
            return
        tmp = os.path.join(gt, case + ".tmp.vtk")
        subprocess.run([a.avm, "fit", "--case", os.path.join(cohort, case), "--out", tmp, "--quiet"],
                       check=True, stdout=subprocess.DEVNULL)
        os.replace(tmp, out)
    if not a.partial:
        with ThreadPoolExecutor(a.jobs) as ex:
            list(ex.map(fit, cases))

    npy = os.path.join(work, "npy"); os.makedirs(npy, exist_ok=True)
    for case in cases:
        build_case_npz(work, case, split[case], os.path.join(cohort, case, "ct.nii.gz"), os.path.join(gt, case + ".vtk"),
                       a.seed, int(case.split("_")[1]), a.crops_per_train_case, a.jitter_mm)


def build_case_npz(work, case, split, ct_path, gt_path, seed, index, crops_per_train_case, jitter_mm):
    """WORK/npy/CASE.npz (see the module docstring); skipped when it exists. Also used by avm_manifest.py."""
    rng = np.random.default_rng([seed, index])  # per case: resumable, order-free
    out = os.path.join(work, "npy", case + ".npz")
    k = crops_per_train_case if split == "train" else 1
    jit = rng.uniform(-jitter_mm, jitter_mm, size=(k, 3)); jit[0] = 0
    if os.path.exists(out):
        return
    vol, m_lps = C.read_ct_lps(ct_path)
    nodes = C.read_vtk_points(gt_path)
    centre = 0.5 * (nodes.min(0) + nodes.max(0))
    loc = C.localiser_input(vol, m_lps)
    loc_c = C.lps_to_loc_norm(centre, m_lps, vol.shape)
    crops, tn = [], []
    for j in range(k):
        c = centre + jit[j]
        crops.append(C.crop(vol, m_lps, c))
        tn.append(C.lps_to_crop_norm(nodes, c))
    np.savez(out + ".tmp.npz", loc=loc.astype(np.float32), loc_c=loc_c.astype(np.float32),
             centre=centre, crops=np.stack(crops).astype(np.float32), nodes=np.stack(tn).astype(np.float32),
             split=split, m=m_lps, shape=np.array(vol.shape))
    os.replace(out + ".tmp.npz", out)
    print(case, split, "centre", np.round(centre, 2), flush=True)


if __name__ == "__main__":
    main()
