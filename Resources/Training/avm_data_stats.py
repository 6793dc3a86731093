"""What a model was trained on, for its sidecar ("training_data", read by avm infer: avm_infer_domain.h)
and its model card: the cohort (manifest hash, cases per split, families), the training CTs' voxel
spacing and field of view per index axis, the training crops' 1st/50th/99th intensity percentiles
(normalised units, as the network sees them), and the augmentation."""
import json, os

import numpy as np


def training_data(work, data, augmentation):
    """data: {"train": [cases with "case"], "val": [...], "test": [...]} as the training scripts load them."""
    spacing, fov, pct = [], [], []
    for d in data["train"]:
        z = np.load(os.path.join(work, "npy", d["case"] + ".npz"))
        m, shape = np.asarray(z["m"], float), np.asarray(z["shape"], float)
        s = np.linalg.norm(m[:3, :3], axis=0)
        spacing.append(s)
        fov.append(s * shape)
        for c in z["crops"]:
            pct.append(np.percentile(c, [1, 50, 99], method="nearest"))
    spacing, fov, pct = np.array(spacing), np.array(fov), np.array(pct)
    out = dict(cases={k: len(v) for k, v in data.items()},
               spacing_mm=dict(min=spacing.min(0).tolist(), max=spacing.max(0).tolist()),
               field_of_view_mm=dict(min=fov.min(0).tolist(), max=fov.max(0).tolist()),
               crop_percentiles=dict(p=[1, 50, 99], min=pct.min(0).tolist(), max=pct.max(0).tolist()),
               augmentation=augmentation)
    mc = os.path.join(work, "manifest_cases.json")
    if os.path.isfile(mc):
        info = json.load(open(mc))
        out["manifest_sha256"] = info["manifest_sha256"]
        out["families"] = sorted({c["family"] for c in info["cases"].values() if c["family"]})
        out["source"] = "manifest"
    else:
        out["source"] = "avm synth cohort (prepare_data.py)"
        fams = set()
        for split in data.values():
            for d in split:
                t = os.path.join(work, "cohort", d["case"], "truth.json")
                if os.path.isfile(t):
                    fams.add(str(json.load(open(t)).get("family", 1)))
        out["families"] = sorted(fams)
    return out


def card_lines(td):
    """Markdown lines for the model card."""
    f = lambda v: ", ".join("%.3g" % x for x in v)
    L = ["## Training data\n",
         "Source: %s%s. Cases per split: train %d, val %d, test %d. Families: %s."
         % (td["source"], (" (SHA-256 %s)" % td["manifest_sha256"]) if "manifest_sha256" in td else "",
            td["cases"]["train"], td["cases"]["val"], td["cases"]["test"], ", ".join(td["families"]) or "not recorded"),
         "Voxel spacing (i, j, k) %s to %s mm; field of view %s to %s mm; crop intensity percentiles "
         "(1st, 50th, 99th, normalised) %s to %s." % (f(td["spacing_mm"]["min"]), f(td["spacing_mm"]["max"]),
                                                       f(td["field_of_view_mm"]["min"]), f(td["field_of_view_mm"]["max"]),
                                                       f(td["crop_percentiles"]["min"]), f(td["crop_percentiles"]["max"])),
         "Augmentation: %s. `avm infer` warns (and still predicts) for a CT outside these ranges.\n"
         % json.dumps(td["augmentation"])]
    return L
