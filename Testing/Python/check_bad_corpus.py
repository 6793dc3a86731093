#!/usr/bin/python3
"""Runs every avm command that reads a kind of file on each file of the bad-input corpus
(Testing/Data/bad/<kind>/) and requires, for each run:
  - a non-zero exit that is not a signal (1, or 2 for usage errors),
  - exactly one line on stderr, "avm <command>: error: ...", that names the bad file and
    says more than its name (no VTK or MetaIO chatter, no sanitizer report),
  - an empty output directory afterwards (no output, no temporary file).
usage: check_bad_corpus.py AVM DATA_DIR RESOURCES_DIR
"""
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

AVM, DATA, RESOURCES = sys.argv[1], sys.argv[2], sys.argv[3]
BAD = os.path.join(DATA, "bad")
TEMPLATE = os.path.join(RESOURCES, "Templates", "avm_template_default.vtp")
CHATTER = re.compile(r"AddressSanitizer|LeakSanitizer|runtime error|ERROR: In |Warning: In |MetaImage:|vtk\w+ \(0x")

# Files that are valid input for some reader (so a command may accept them): kind/file -> commands skipped.
VALID_FOR = {
    "mesh/template_no_node_sets.vtk": {"evaluate", "info"},
    "mesh/template_no_landmarks.vtk": {"evaluate", "info"},
    "mesh/mesh_component_id_out_of_range.vtk": {"evaluate", "info"},
}
# Faults whose message must say a particular thing (lower case substring).
EXPECT = {
    "dicom/mixed_series_same_positions": "series",
    "dicom/mixed_series_interleaved": "series",
    "volume/nifti_absurd_dims.nii": "avm_max_image_dimension",
    "volume/nrrd_absurd_sizes.nrrd": "avm_max_image_voxels",
    "surface/ply_vertex_count_4e9.ply": "avm_max_mesh_points",
    "surface/ply_binary_truncated.ply": "truncated",
    "surface/stl_binary_truncated.stl": "truncated",
    "volume/nrrd_sizes_bigger_than_data.nrrd": "truncated",
    "volume/mha_dims_bigger_than_data.mha": "truncated",
    "mesh/template_no_node_sets.vtk": "node set",
    "mesh/template_no_landmarks.vtk": "landmark",
    "model/weights_dtype_f64.safetensors": "f32",
    "model/weights_offsets_past_end.safetensors": "outside",
    "model/weights_header_length_huge.safetensors": "header length",
    "model/weights_tensors_overlap.safetensors": "overlaps",
    "surface/limit_vtp_lz4_offsets_last_1e12.vtp": "the last offset",
    "surface/limit_vtp_lzma_offsets_last_1e12.vtp": "the last offset",
}

failures = []
runs = 0
tmp = tempfile.mkdtemp(prefix="avm-bad-corpus-")


def run(label, args, names, expect=None, env=None):
    """Run avm args with a fresh output dir (the token OUT in args); check the contract."""
    global runs
    runs += 1
    out = os.path.join(tmp, "out%d" % runs)
    os.mkdir(out)
    args = [a.replace("OUT", out) for a in args]
    e = dict(os.environ)
    e.update(env or {})
    try:
        p = subprocess.run([AVM] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=300, env=e)
    except subprocess.TimeoutExpired:
        failures.append("%s: timed out: %s" % (label, " ".join(args)))
        return
    err = p.stderr.decode(errors="replace")
    lines = [l for l in err.splitlines() if l.strip()]
    problems = []
    if p.returncode == 0:
        problems.append("exit 0 (accepted)")
    elif p.returncode < 0 or p.returncode > 2:
        problems.append("exit %d (crash or signal)" % p.returncode)
    if len(lines) != 1:
        problems.append("%d stderr lines, expected 1" % len(lines))
    if CHATTER.search(err):
        problems.append("chatter or sanitizer report on stderr")
    if lines:
        line = lines[0]
        if not re.match(r"avm( \w+)?: error: ", line):
            problems.append("first line is not 'avm <command>: error: ...'")
        named = [n for n in names if n in line]
        if not named:
            problems.append("message does not name %s" % names[0])
        elif len(line) < len(line.split(named[0])[0]) + len(named[0]) + 12:
            problems.append("message names the file but no fault")
        if expect and expect not in line.lower():
            problems.append("message does not say '%s'" % expect)
    left = os.listdir(out)
    if left:
        problems.append("left in the output directory: %s" % ", ".join(sorted(left)))
    if problems:
        failures.append("%s: avm %s\n    %s\n    stderr: %s" % (label, " ".join(args), "; ".join(problems),
                                                                 err.strip()[:600]))
    shutil.rmtree(out, ignore_errors=True)


def files(kind):
    d = os.path.join(BAD, kind)
    return sorted(os.path.join(d, f) for f in os.listdir(d) if f != "README.md")


# A good case to combine the bad files with: avm synth, small and without CT.
good_root = os.path.join(tmp, "good")
subprocess.run([AVM, "synth", "--count", "1", "--no-ct", "--triangles", "2000", "--out", good_root], check=True,
               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
GOOD = os.path.join(good_root, "case_0000")


def case_copy(name, replace=None, remove=()):
    d = os.path.join(tmp, "cases", name)
    shutil.copytree(GOOD, d)
    for f in remove:
        os.remove(os.path.join(d, f))
    for target, source in (replace or {}).items():
        shutil.copyfile(source, os.path.join(d, target))
    return d


def rel(path):
    return os.path.relpath(path, BAD)


# Surfaces: info, fit (--wall), and, for .vtp, a case whose wall.vtp it is (fit --case, evaluate --case).
for f in files("surface"):
    r = rel(f)
    run(r, ["info", f], [f], EXPECT.get(r))
    run(r, ["fit", "--case", GOOD, "--wall", f, "--out", "OUT/fit.vtp", "--quiet"], [f], EXPECT.get(r))
    if f.endswith(".vtp"):
        c = case_copy(os.path.basename(f), {"wall.vtp": f})
        w = os.path.join(c, "wall.vtp")
        run(r + " as case wall.vtp", ["fit", "--case", c, "--out", "OUT/fit.vtp", "--quiet"], [w])
        run(r + " as case wall.vtp", ["evaluate", "--mesh", TEMPLATE, "--case", c, "--json", "OUT/e.json", "--quiet"], [w])

# Quad meshes and templates: every command that reads one.
for f in files("mesh"):
    r = rel(f)
    skip = VALID_FOR.get(r, set())
    x = EXPECT.get(r)
    run(r, ["fit", "--case", GOOD, "--template", f, "--out", "OUT/fit.vtp", "--quiet"], [f], x)
    if "evaluate" not in skip:
        run(r, ["evaluate", "--mesh", f, "--case", GOOD, "--json", "OUT/e.json", "--quiet"], [f])
        run(r, ["evaluate", "--mesh", TEMPLATE, "--reference", f, "--json", "OUT/e.json", "--quiet"], [f])
    run(r, ["export", "--mesh", f, "--format", "inp", "--out", "OUT/x.inp"], [f])
    run(r, ["export", "--mesh", f, "--format", "vtu", "--solid", "--out", "OUT/x.vtu"], [f])
    run(r, ["measure", "--mesh", f, "--json", "OUT/m.json"], [f])
    if "info" not in skip and not f.endswith((".vtk", ".vtp")) or r in ("mesh/template_truncated.vtp",
                                                                          "mesh/template_corrupt_zlib.vtp",
                                                                          "mesh/mesh_empty_file.vtp"):
        run(r, ["info", f], [f])

# Volumes and DICOM folders: only avm info reads them.
for f in files("volume") + files("dicom"):
    run(rel(f), ["info", f], [f], EXPECT.get(rel(f)))
for f in files("dicom_good"):  # control: the hand-written DICOM is readable when it is one series
    p = subprocess.run([AVM, "info", f], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    if p.returncode != 0:
        failures.append("control %s: avm info failed: %s" % (rel(f), p.stderr.decode(errors="replace")))

# Markups: info, fit (--landmarks, --curves-dir), evaluate (--landmarks).
curves = os.path.join(tmp, "curves")
for f in files("markups") + files("fit_markups"):
    r = rel(f)
    base = os.path.basename(f)
    if r.startswith("markups/"):
        run(r, ["info", f], [f])
    if "landmarks" in base or r.startswith("markups/"):
        run(r, ["fit", "--case", GOOD, "--landmarks", f, "--out", "OUT/fit.vtp", "--quiet"], [f])
        run(r, ["evaluate", "--mesh", TEMPLATE, "--case", GOOD, "--landmarks", f, "--json", "OUT/e.json", "--quiet"],
            [f])
    if "landmarks" not in base:
        shutil.rmtree(curves, ignore_errors=True)
        shutil.copytree(GOOD, curves)
        target = os.path.join(curves, "wall_inflow.mrk.json")
        shutil.copyfile(f, target)
        run(r + " as wall_inflow", ["fit", "--case", GOOD, "--wall", os.path.join(GOOD, "wall.vtp"), "--curves-dir",
                                    curves, "--out", "OUT/fit.vtp", "--quiet"], [target, "curve wall_inflow"])

# Case folders missing a component (made from the good case; Testing/Data/bad/case/README.md).
for name, remove, commands in [
    # evaluate --case skips a region whose surface is absent, with a note (by design).
    ("missing_leaflet2_surface", ["leaflet2.vtp"], ("fit",)),
    ("missing_wall_surface", ["wall.vtp"], ("fit",)),
    ("missing_wall_inflow_curve", ["wall_inflow.mrk.json"], ("fit",)),
    ("missing_leaflet1_free_edge_curve", ["leaflet1_free_edge.mrk.json"], ("fit",)),
]:
    c = case_copy(name, remove=remove)
    missing = os.path.join(c, remove[0])
    if "fit" in commands:
        run("case/" + name, ["fit", "--case", c, "--out", "OUT/fit.vtp", "--quiet"], [missing], "missing")
    if "evaluate" in commands:
        run("case/" + name, ["evaluate", "--mesh", TEMPLATE, "--case", c, "--json", "OUT/e.json", "--quiet"], [missing])
c = case_copy("landmarks_unknown_labels", {"landmarks.mrk.json": os.path.join(BAD, "fit_markups",
                                                                             "landmarks_unknown_labels.mrk.json")})
run("case/landmarks_unknown_labels", ["fit", "--case", c, "--out", "OUT/fit.vtp", "--quiet"],
    [os.path.join(c, "landmarks.mrk.json")], "x99")
run("case/not_a_folder", ["fit", "--case", os.path.join(tmp, "no_such_case"), "--out", "OUT/fit.vtp", "--quiet"],
    [os.path.join(tmp, "no_such_case")])

# Limits: the environment variables lower (and raise) them; a bad value is a usage error.
wall = os.path.join(GOOD, "wall.vtp")
run("limit AVM_MAX_MESH_POINTS", ["info", wall], [wall], "avm_max_mesh_points", {"AVM_MAX_MESH_POINTS": "10"})
run("limit AVM_MAX_MESH_POINTS (template)", ["export", "--mesh", TEMPLATE, "--format", "inp", "--out", "OUT/x.inp"],
    [TEMPLATE], "limit", {"AVM_MAX_MESH_POINTS": "100"})
run("limit AVM_MAX_POLYLINE_POINTS", ["info", os.path.join(GOOD, "wall_inflow.mrk.json")],
    [os.path.join(GOOD, "wall_inflow.mrk.json")], "avm_max_polyline_points", {"AVM_MAX_POLYLINE_POINTS": "3"})
good_nii = os.path.join(tmp, "good.nii")
subprocess.run(["/usr/bin/python3", "-c", "import sys; sys.path.insert(0, %r); import make_corpus as m; "
                "open(%r, 'wb').write(m.nifti((8, 8, 8)))" % (BAD, good_nii)], check=True)
run("limit AVM_MAX_IMAGE_VOXELS", ["info", good_nii], [good_nii], "avm_max_image_voxels", {"AVM_MAX_IMAGE_VOXELS": "100"})
run("limit AVM_MAX_IMAGE_DIMENSION", ["info", good_nii], [good_nii], "limit", {"AVM_MAX_IMAGE_DIMENSION": "4"})
p = subprocess.run([AVM, "info", good_nii], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                   env=dict(os.environ, AVM_MAX_IMAGE_VOXELS="512"))
if p.returncode != 0:
    failures.append("AVM_MAX_IMAGE_VOXELS=512 should accept an 8^3 image: %s" % p.stderr.decode())
# UNet-GCN weights (model/): a model folder around each file, the sidecar for the shipped template
# (the weights are read before the network, so the .onnx is an empty placeholder).
info = subprocess.run([AVM, "info", TEMPLATE], stdout=subprocess.PIPE, stderr=subprocess.PIPE).stdout.decode()
n_nodes, n_quads = [int(v) for v in re.search(r"(\d+) nodes, (\d+) quads", info).groups()]
for f in files("model"):
    d = os.path.join(tmp, "models", os.path.basename(f))
    os.makedirs(d)
    weights = os.path.join(d, os.path.basename(f))
    shutil.copyfile(f, weights)
    open(os.path.join(d, "m.onnx"), "wb").close()
    with open(os.path.join(d, "m_nodes.bin"), "wb") as fo:
        fo.write(b"\0" * (12 * n_nodes))
    sidecar = {"format": "avm-unetgcn", "format_version": 1, "architecture": "unet-gcn", "network": "m.onnx",
               "feature_outputs": [{"name": "e3", "channels": 64, "size": 4}, {"name": "d2", "channels": 32, "size": 8}],
               "gcn_weights": os.path.basename(f),
               "gcn": {"blocks": [{"features": ["e3", "d2"], "hidden": 64, "residual_units": 1}],
                       "activation": "leaky_relu", "negative_slope": 0.01, "disp_scale": 0.1},
               "adjacency": "template_quad_edges", "crop_size": 32, "spacing_mm": 1.875,
               "intensity": {"hu_min": -500.0, "hu_max": 1200.0, "hu_outside": -1000.0},
               "node_count": n_nodes, "quad_count": n_quads, "nodes_file": "m_nodes.bin"}
    with open(os.path.join(d, "m.json"), "w") as fo:
        json.dump(sidecar, fo)
    run(rel(f), ["infer", "--ct", good_nii, "--model", os.path.join(d, "m.onnx"), "--template", TEMPLATE,
                 "--out", "OUT/pred.vtk"], [weights], EXPECT.get(rel(f)))
run("bad AVM_MAX_MESH_POINTS value", ["info", wall], ["AVM_MAX_MESH_POINTS"], None, {"AVM_MAX_MESH_POINTS": "lots"})

# synth's option parsing: usage errors, nothing created.
for args in (["--count", "0"], ["--count", "abc"], ["--count", "1e3"], ["--noise", "-1"], ["--noise", "nan"],
             ["--triangles", "10"], ["--seed", "-1"], ["--count", "1", "--case", "5"], ["--bogus"],
             ["--count"], ["extra_argument"]):
    bad = args[-1] if args[-1] not in ("--count",) else "--count"
    name = [a for a in args if a.startswith("--")] or args
    run("synth " + " ".join(args), ["synth", "--out", "OUT/cohort"] + args, [bad, name[-1]])
run("synth without --out", ["synth", "--count", "1"], ["--out"])

shutil.rmtree(tmp, ignore_errors=True)
for f in failures:
    print("FAIL", f)
print("bad-input corpus: %d runs, %d failures" % (runs, len(failures)))
sys.exit(1 if failures else 0)
