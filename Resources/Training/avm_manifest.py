"""Training on a lab's own cohort: a manifest CSV -> the work-directory layout the training scripts read.

  /usr/bin/python3 Resources/Training/train_unetdisp.py --manifest cohort.csv --avm build/bin/avm --work W --out M

The manifest (CSV, header row; relative paths are relative to the manifest) has one row per case:
  case_id   unique, letters, digits and _-.
  ct        the CT (NIfTI .nii/.nii.gz), or omitted when case_dir holds ct.nii.gz
  mesh      a fitted quad mesh of the template (.vtk/.vtp), or
  case_dir  a case folder (surfaces, curves, landmarks: what `avm fit` takes) fitted first by
            `avm batch --steps fit`; a row with a mesh uses the mesh
  split     train, val or test; when the column is absent (or a cell is empty) the splits are drawn
            (seeded: 70/15/15, at least one case for val and for test when there are 3 or more cases)
            and written back into the manifest (atomically, other columns kept)
  family    optional, recorded in the model card and sidecar
A bad manifest (missing file, duplicate id, CT without a mesh, unknown split) is refused with one
message naming the manifest and the row. Nothing of `avm synth` is used.

Layout written into WORK (what prepare_data.py makes for the synthetic cohort):
  WORK/cohort/case_NNNN/ct.nii.gz   a link to the row's CT;   WORK/gt/case_NNNN.vtk the mesh
  WORK/npy/case_NNNN.npz            crops and targets (prepare_data.build_case_npz)
  WORK/manifest_cases.json          case_NNNN -> case_id, split, family, files; the manifest's SHA-256
"""
import csv, hashlib, io, json, os, re, subprocess, tempfile

import numpy as np

NAME = re.compile(r"^[A-Za-z0-9_.-]{1,63}$")
SPLITS = ("train", "val", "test")


class ManifestError(Exception):
    pass


def _sha256(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def read_manifest(path):
    """Rows as dicts (resolved paths), the header, and whether splits were complete. Raises ManifestError."""
    if not os.path.isfile(path):
        raise ManifestError("%s: no such manifest" % path)
    base = os.path.dirname(os.path.abspath(path))
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        header = [h.strip() for h in (reader.fieldnames or [])]
        reader.fieldnames = header
        rows = list(reader)
    if "case_id" not in header:
        raise ManifestError("%s: the header has no case_id column" % path)
    if "mesh" not in header and "case_dir" not in header:
        raise ManifestError("%s: the header has neither a mesh nor a case_dir column" % path)
    seen, out = {}, []
    for n, r in enumerate(rows, start=2):  # line numbers as an editor shows them
        where = "%s: row %d" % (path, n)
        cid = (r.get("case_id") or "").strip()
        if not NAME.match(cid):
            raise ManifestError("%s: case_id '%s' is not 1-63 letters, digits or _-." % (where, cid))
        where += " (case_id %s)" % cid
        if cid in seen:
            raise ManifestError("%s: duplicate case_id (first on row %d)" % (where, seen[cid]))
        seen[cid] = n
        def resolve(key):
            v = (r.get(key) or "").strip()
            return os.path.normpath(os.path.join(base, v)) if v else ""
        ct, mesh, case_dir = resolve("ct"), resolve("mesh"), resolve("case_dir")
        if not ct and case_dir:
            ct = os.path.join(case_dir, "ct.nii.gz")
        if not ct:
            raise ManifestError("%s: no ct (and no case_dir holding ct.nii.gz)" % where)
        if not os.path.isfile(ct):
            raise ManifestError("%s: CT %s: no such file" % (where, ct))
        if not (ct.endswith(".nii") or ct.endswith(".nii.gz")):
            raise ManifestError("%s: CT %s: training reads NIfTI (.nii/.nii.gz) CTs" % (where, ct))
        if mesh and not os.path.isfile(mesh):
            raise ManifestError("%s: mesh %s: no such file" % (where, mesh))
        if not mesh and not case_dir:
            raise ManifestError("%s: the CT has no mesh (give a mesh, or a case_dir to fit)" % where)
        if not mesh and not os.path.isdir(case_dir):
            raise ManifestError("%s: case_dir %s: no such folder" % (where, case_dir))
        split = (r.get("split") or "").strip()
        if split and split not in SPLITS:
            raise ManifestError("%s: split '%s' is not train, val or test" % (where, split))
        out.append(dict(row=n, case_id=cid, ct=ct, mesh=mesh, case_dir=case_dir, split=split,
                        family=(r.get("family") or "").strip(), raw=r))
    if not out:
        raise ManifestError("%s: no cases" % path)
    return out, header


def draw_splits(rows, seed):
    """Seeded 70/15/15 over the rows without a split; at least one val and one test case from 3 cases on."""
    todo = [r for r in rows if not r["split"]]
    if not todo:
        return False
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(todo))
    n = len(todo)
    n_val = max(1, int(round(0.15 * n))) if n >= 3 else 0
    n_test = max(1, int(round(0.15 * n))) if n >= 3 else 0
    for k, i in enumerate(order):
        todo[i]["split"] = "val" if k < n_val else ("test" if k < n_val + n_test else "train")
    return True


def write_back(path, rows, header):
    """The manifest with its split column filled in (temporary file, then rename)."""
    cols = header + ([] if "split" in header else ["split"])
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    for r in rows:
        raw = dict(r["raw"])
        raw["split"] = r["split"]
        w.writerow({c: raw.get(c, "") for c in cols})
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".avm-manifest-", dir=d)
    with os.fdopen(fd, "w") as f:
        f.write(buf.getvalue())
    os.replace(tmp, path)


def fit_case_dirs(rows, work, avm, jobs, log):
    """Rows with a case_dir and no mesh: `avm batch --steps fit`; their mesh becomes the fit."""
    todo = [r for r in rows if not r["mesh"]]
    if not todo:
        return
    if not avm:
        raise ManifestError("%d rows need fitting (case_dir without mesh): give --avm" % len(todo))
    sub = os.path.join(work, "fit_manifest.csv")
    with open(sub, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["case_id", "case_dir"])
        for r in todo:
            w.writerow([r["case_id"], r["case_dir"]])
    out = os.path.join(work, "fit_batch")
    log("fitting %d cases with avm batch --steps fit" % len(todo))
    res = subprocess.run([avm, "batch", "--manifest", sub, "--steps", "fit", "--out", out, "--jobs", str(jobs)],
                         capture_output=True, text=True)
    for r in todo:
        m = os.path.join(out, "cases", r["case_id"], "fit.vtp")
        if not os.path.isfile(m):
            raise ManifestError("row %d (case_id %s): avm batch did not fit %s:\n%s" % (r["row"], r["case_id"],
                                r["case_dir"], (res.stderr or res.stdout)[-2000:]))
        r["mesh"] = m


def mesh_to_legacy(src, dst):
    """Any mesh VTK reads -> the legacy binary .vtk the training scripts parse (avm_net_common.read_vtk_*)."""
    import vtk
    if src.endswith(".vtp"):
        rd = vtk.vtkXMLPolyDataReader()
    elif src.endswith(".vtk"):
        rd = vtk.vtkPolyDataReader()
    else:
        raise ManifestError("%s: a mesh is .vtp or .vtk" % src)
    rd.SetFileName(src)
    rd.Update()
    pd = rd.GetOutput()
    if pd.GetNumberOfPoints() == 0 or pd.GetNumberOfPolys() == 0:
        raise ManifestError("%s: not a readable quad mesh" % src)
    w = vtk.vtkPolyDataWriter()
    w.SetInputData(pd)
    w.SetFileTypeToBinary()
    w.SetFileName(dst + ".tmp")
    if not w.Write():
        raise ManifestError("%s: cannot write" % dst)
    os.replace(dst + ".tmp", dst)


def prepare(manifest, work, avm="", jobs=1, seed=1, crops_per_train_case=4, jitter_mm=4.0, log=print):
    """Validate the manifest, draw and write back missing splits, fit case folders, build WORK's layout."""
    import prepare_data  # the npz step shared with the synthetic cohort
    rows, header = read_manifest(manifest)
    if draw_splits(rows, seed):
        write_back(manifest, rows, header)
        log("%s: splits drawn (seed %d) and written back" % (manifest, seed))
    os.makedirs(work, exist_ok=True)
    fit_case_dirs(rows, work, avm, jobs, log)
    for sub in ("cohort", "gt", "npy"):
        os.makedirs(os.path.join(work, sub), exist_ok=True)
    cases = {}
    n_nodes = None
    for i, r in enumerate(rows):
        case = "case_%04d" % i
        cdir = os.path.join(work, "cohort", case)
        os.makedirs(cdir, exist_ok=True)
        link = os.path.join(cdir, "ct.nii.gz" if r["ct"].endswith(".gz") else "ct.nii")
        if os.path.lexists(link):
            os.remove(link)
        os.symlink(os.path.abspath(r["ct"]), link)
        if not r["ct"].endswith(".gz"):  # the scripts read ct.nii.gz
            raise ManifestError("row %d (case_id %s): give the CT gzipped (.nii.gz)" % (r["row"], r["case_id"]))
        gt = os.path.join(work, "gt", case + ".vtk")
        mesh_to_legacy(r["mesh"], gt)
        import avm_net_common as C
        n = len(C.read_vtk_points(gt))
        if n_nodes is None:
            n_nodes = n
        elif n != n_nodes:
            raise ManifestError("row %d (case_id %s): mesh %s has %d nodes, the first mesh %d: every mesh must be a "
                                "fit of the same template" % (r["row"], r["case_id"], r["mesh"], n, n_nodes))
        prepare_data.build_case_npz(work, case, r["split"], os.path.join(cdir, "ct.nii.gz"), gt, seed, i,
                                    crops_per_train_case, jitter_mm)
        cases[case] = dict(case_id=r["case_id"], split=r["split"], family=r["family"], ct=r["ct"], mesh=r["mesh"])
    info = dict(manifest=os.path.abspath(manifest), manifest_sha256=_sha256(manifest), cases=cases)
    with open(os.path.join(work, "manifest_cases.json"), "w") as f:
        json.dump(info, f, indent=1)
    counts = {s: sum(1 for c in cases.values() if c["split"] == s) for s in SPLITS}
    log("manifest %s: %d cases (train %d, val %d, test %d)" % (manifest, len(cases), counts["train"], counts["val"],
                                                               counts["test"]))
    if counts["train"] == 0:
        raise ManifestError("%s: no case is in the train split" % manifest)
    return info
