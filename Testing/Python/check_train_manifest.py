#!/usr/bin/python3
"""Training on a lab's own cohort, end to end on a tiny cohort: manifest -> train_unetdisp.py
--manifest (1 epoch, base width 4) -> ONNX + sidecar with training_data -> avm infer --model loads it
and predicts, and reports the CT against the training data; then train_unetgcn.py --manifest (quad
setting, 2 steps) from the same manifest, its sidecar and card, and avm infer --model with it. Bad manifests (a missing file, a
duplicate id, a CT without a mesh) are refused with one message naming the row.

The 4 cases are made here by avm synth (test data only: the training code never calls it); 3 rows
give a mesh fitted here, 1 row a case folder the training script has fitted by avm batch; the
manifest has no split column, so the splits are drawn and written back.

usage: check_train_manifest.py PATH/TO/avm
"""
import csv, json, os, sys, tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
TRAIN = os.path.join(HERE, "..", "..", "Resources", "Training")
sys.path.insert(0, HERE)
from check_common import Failures, run  # noqa: E402


def train(avm, manifest, work, out, expect=0):
    # a refusal comes before any training: only a real run goes to nice 19 (it holds a core)
    cmd = (["nice", "-n", "19"] if expect == 0 else []) + ["/usr/bin/python3", os.path.join(TRAIN, "train_unetdisp.py"), "--manifest", manifest,
           "--avm", avm, "--work", work, "--out", out, "--epochs", "1", "--loc-epochs", "1", "--base", "4",
           "--loc-base", "4", "--samples-per-case", "1"]
    return run(cmd, expect=expect)


def main():
    avm = sys.argv[1]
    failures = Failures()
    with tempfile.TemporaryDirectory() as tmp:
        run([avm, "synth", "--count", "4", "--seed", "5", "--triangles", "20000", "--out", f"{tmp}/syn"])
        for i in range(3):
            run([avm, "fit", "--case", f"{tmp}/syn/case_000{i}", "--out", f"{tmp}/fit{i}.vtp", "--quiet"])
        rows = [("A0", "syn/case_0000/ct.nii.gz", "fit0.vtp", ""), ("A1", "syn/case_0001/ct.nii.gz", "fit1.vtp", ""),
                ("A2", "syn/case_0002/ct.nii.gz", "fit2.vtp", ""), ("B3", "", "", "syn/case_0003")]

        def manifest(name, body):
            path = f"{tmp}/{name}.csv"
            with open(path, "w", newline="") as f:
                w = csv.writer(f, lineterminator="\n")
                w.writerow(["case_id", "ct", "mesh", "case_dir"])
                w.writerows(body)
            return path

        # refusals: one message naming the row, nothing trained
        bad = [("missing", [rows[0], ("A1", "syn/case_0001/ct.nii.gz", "nowhere.vtp", "")], ["row 3", "A1", "nowhere.vtp"]),
               ("duplicate", [rows[0], ("A0", "syn/case_0001/ct.nii.gz", "fit1.vtp", "")], ["row 3", "duplicate"]),
               ("nomesh", [rows[0], ("C1", "syn/case_0001/ct.nii.gz", "", "")], ["row 3", "C1", "no mesh"])]
        for name, body, words in bad:
            r = train(avm, manifest(name, body), f"{tmp}/work_{name}", f"{tmp}/model_{name}", expect=1)
            msg = [l for l in r.stderr.splitlines() if "error" in l]
            if len(msg) != 1 or not all(w in msg[0] for w in words):
                failures.fail(f"bad manifest {name}: {r.stderr.strip()[-400:]!r} is not one message naming {words}")
            if os.path.exists(f"{tmp}/model_{name}/avm_unetdisp.onnx"):
                failures.fail(f"bad manifest {name}: a model was written")

        good = manifest("cohort", rows)
        r = train(avm, good, f"{tmp}/work", f"{tmp}/model")
        print("\n".join(l for l in r.stdout.splitlines() if "manifest" in l or "epoch" in l or "done" in l))
        splits = [row["split"] for row in csv.DictReader(open(good))]
        print("splits written back:", splits)
        if sorted(set(splits)) != ["test", "train", "val"]:
            failures.fail(f"splits written back {splits}: expected train, val and test")
        side = json.load(open(f"{tmp}/model/avm_unetdisp.json"))
        td = side.get("training_data", {})
        for key in ("manifest_sha256", "cases", "spacing_mm", "field_of_view_mm", "crop_percentiles", "augmentation", "families"):
            if key not in td:
                failures.fail(f"sidecar training_data lacks {key}")
        if td.get("cases", {}).get("train") != splits.count("train"):
            failures.fail(f"sidecar counts {td.get('cases')} but the manifest has {splits.count('train')} train cases")
        card = open(f"{tmp}/model/avm_unetdisp_card.md").read()
        if "## Training data" not in card or td.get("manifest_sha256", "?") not in card:
            failures.fail("the model card does not record the training data")
        # the model predicts, and the CT of a training case is inside its training data
        train_ct = {"A0": "case_0000", "A1": "case_0001", "A2": "case_0002", "B3": "case_0003"}[
            next(row["case_id"] for row in csv.DictReader(open(good)) if row["split"] == "train")]
        r = run([avm, "infer", "--ct", f"{tmp}/syn/{train_ct}/ct.nii.gz", "--model", f"{tmp}/model/avm_unetdisp.onnx",
                 "--out", f"{tmp}/pred.vtp", "--timings"])
        timing = json.loads(r.stdout.strip().splitlines()[-1])
        print("avm infer --model:", json.dumps(timing["training_domain"]))
        if not timing["training_domain"]["known"] or not os.path.isfile(f"{tmp}/pred.vtp"):
            failures.fail("avm infer did not read the trained model's training data or predict")
        if any("spacing" in w or "field of view" in w for w in timing["training_domain"]["warnings"]):
            failures.fail("a training case's CT is reported outside the training data's spacing or field of view")
        # a CT of another spacing is warned about, and still predicted
        side["training_data"]["spacing_mm"] = {"min": [0.3, 0.3, 0.3], "max": [0.4, 0.4, 0.4]}
        json.dump(side, open(f"{tmp}/model/avm_unetdisp.json", "w"))
        r = run([avm, "infer", "--ct", f"{tmp}/syn/{train_ct}/ct.nii.gz", "--model", f"{tmp}/model/avm_unetdisp.onnx",
                 "--out", f"{tmp}/pred2.vtp", "--timings"])
        if "warning" not in r.stderr or "spacing" not in r.stderr or not os.path.isfile(f"{tmp}/pred2.vtp"):
            failures.fail(f"no spacing warning for a CT outside the training spacing: {r.stderr!r}")

        # UNet-GCN (quad setting) from the same manifest: train_unetgcn.py fills WORK again from the manifest
        # (the splits now in it are kept), trains a few steps beside the UNet-Disp model (whose localiser its
        # sidecar names), and avm infer --model predicts with it
        r = run(["nice", "-n", "19", "/usr/bin/python3", os.path.join(TRAIN, "train_unetgcn.py"), "--setting", "quad",
                 "--manifest", good, "--avm", avm, "--work", f"{tmp}/work", "--out", f"{tmp}/model", "--base", "4",
                 "--steps", "2", "--max-minutes", "0"])
        print("\n".join(l for l in r.stdout.splitlines() if "manifest" in l or "setting" in l or "done" in l))
        if [row["split"] for row in csv.DictReader(open(good))] != splits:
            failures.fail("train_unetgcn.py --manifest changed the splits already written back")
        gside = json.load(open(f"{tmp}/model/avm_unetgcn_quad.json"))
        gtd = gside.get("training_data", {})
        if gtd.get("manifest_sha256") != td.get("manifest_sha256") or gtd.get("cases") != td.get("cases"):
            failures.fail(f"UNet-GCN sidecar training_data {gtd.get('cases')} does not record the manifest's cases")
        gcard = open(f"{tmp}/model/avm_unetgcn_quad_card.md").read()
        if "## Training data" not in gcard or gtd.get("manifest_sha256", "?") not in gcard:
            failures.fail("the UNet-GCN model card does not record the training data")
        r = run([avm, "infer", "--ct", f"{tmp}/syn/{train_ct}/ct.nii.gz", "--model", f"{tmp}/model/avm_unetgcn_quad.onnx",
                 "--out", f"{tmp}/pred_gcn.vtk", "--timings"])
        timing = json.loads(r.stdout.strip().splitlines()[-1])
        print("avm infer --model (UNet-GCN):", json.dumps(timing["training_domain"]))
        import numpy as np  # noqa: E402  (only here: the rest of the check needs no numpy)
        sys.path.insert(0, TRAIN)
        import avm_net_common as C
        pred = C.read_vtk_points(f"{tmp}/pred_gcn.vtk")
        if not timing["training_domain"]["known"] or len(pred) != gside["node_count"] or not np.all(np.isfinite(pred)):
            failures.fail(f"avm infer with the manifest-trained UNet-GCN: {len(pred)} nodes, sidecar "
                            f"{gside.get('node_count')}, training data known {timing['training_domain']['known']}")
    return failures.exit_code()


if __name__ == "__main__":
    sys.exit(main())
