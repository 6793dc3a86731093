#!/usr/bin/python3
"""The avm 3D Slicer CLI modules (bin/slicer-modules/avm-{fit,infer,export,measure}).

1. Every `--xml` is well-formed XML (xml.etree) and equals AorticValveMesher/Cli/slicer/<cmd>.xml
   with the version filled in. Debian ships no SlicerExecutionModel schema (apt-cache search
   finds none), so the description is checked structurally: the executable's required elements,
   every parameter group's label/description, parameter types known to SlicerExecutionModel, every
   parameter's name/label/description, a longflag or flag or an index (contiguous from 0), channels,
   fileExtensions, defaults inside their constraints, enumeration defaults among the elements.
2. Every declared parameter is accepted: each module runs (through its wrapper, as Slicer runs it)
   with a command line built from the XML the way Slicer builds it (flags first, `--longflag value`,
   booleans as a bare flag when true, then the <index> parameters in order), with a value for
   EVERY declared parameter, on a small generated case; every declared output must then exist and
   be readable, and stderr must stay empty (Slicer shows stderr output as "completed with errors").
   Return parameters (simple outputs, no flag) come back through --returnparameterfile as Slicer
   reads them ("name = value", typed) and agree with the module's JSON.
usage: check_slicer_modules.py AVM SOURCE_DIR
"""
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

AVM = os.path.abspath(sys.argv[1])
SOURCE = sys.argv[2]
MODULES_DIR = os.path.join(os.path.dirname(AVM), "slicer-modules")
MODULES = ["fit", "infer", "export", "measure"]
failures = []

# The rules below are those SlicerExecutionModel's ModuleDescriptionParser enforces (read in its
# ModuleDescriptionParser.cxx; ctest check_slicer_parser runs that parser itself where it is
# installed), so that a new parameter breaks this test before it breaks Slicer's module list.
SCALARS = {"integer", "float", "double"}
VECTORS = {"integer-vector", "float-vector", "double-vector", "string-vector"}
ENUMS = {"integer-enumeration", "float-enumeration", "double-enumeration", "string-enumeration"}
FILES = {"file", "directory", "image", "geometry", "pointfile", "transform", "table", "measurement"}
POINTS = {"point", "region"}
KNOWN = SCALARS | VECTORS | ENUMS | FILES | POINTS | {"boolean", "string"}
# Attributes the parser accepts per parameter element (any other is an error there).
ATTRIBUTES = {
    "integer": {"hidden", "multiple"}, "float": {"hidden", "multiple"}, "double": {"hidden", "multiple"},
    "string": {"hidden", "multiple"}, "boolean": {"hidden"},
    "integer-enumeration": {"hidden"}, "float-enumeration": {"hidden"}, "double-enumeration": {"hidden"},
    "string-enumeration": {"hidden"}, "file": {"fileExtensions", "multiple"},
    "point": {"coordinateSystem", "multiple"}, "region": {"coordinateSystem", "multiple"},
    "pointfile": {"fileExtensions", "coordinateSystem", "multiple", "type"},
    "geometry": {"reference", "aggregate", "fileExtensions", "multiple", "type"},
    "transform": {"reference", "fileExtensions", "multiple", "type"},
    "image": {"reference", "hidden", "fileExtensions", "multiple", "type"},
    "table": {"reference", "hidden", "fileExtensions", "multiple", "type"},
    "measurement": {"reference", "hidden", "fileExtensions", "multiple", "type"},
}
BOOLEAN_ATTRIBUTES = {"hidden", "multiple", "aggregate"}  # "true" or "false" only
EXECUTABLE_CHILDREN = {"category", "title", "description", "version", "documentation-url", "license",
                       "contributor", "acknowledgements", "location", "parameters"}
PARAMETER_CHILDREN = {"name", "flag", "longflag", "label", "description", "default", "channel", "index",
                      "element", "constraints"}
IDENTIFIER = r"^[A-Za-z_][A-Za-z0-9_]*$"  # the parser's rule for <name> and <longflag>
NEEDS_EXTENSIONS = {"file", "image", "geometry", "pointfile"}
IMAGE_TYPES = {"scalar", "label", "tensor", "diffusion-weighted", "vector", "any"}
GEOMETRY_TYPES = {"model", "fiberbundle"}


def fail(msg):
    failures.append(msg)
    print("FAIL:", msg)


def text(elem, tag):
    child = elem.find(tag)
    return child.text.strip() if child is not None and child.text else ""


def check_structure(cmd, root):
    """Returns the parameters as dicts (tag, name, flag, index, channel, default, ...)."""
    if root.tag != "executable":
        fail("%s: root element is <%s>, not <executable>" % (cmd, root.tag))
    for tag in ("category", "title", "description", "version", "contributor", "license", "acknowledgements"):
        if not text(root, tag):
            fail("%s: <%s> missing or empty" % (cmd, tag))
    for child in root:
        if child.tag not in EXECUTABLE_CHILDREN:
            fail("%s: <%s> is not an element Slicer's parser knows inside <executable>" % (cmd, child.tag))
    groups = root.findall("parameters")
    if not groups:
        fail("%s: no <parameters> group" % cmd)
    params, names, flags, indices = [], set(), set(), []
    for g in groups:
        if not text(g, "label") or not text(g, "description"):
            fail("%s: a <parameters> group lacks its label or description" % cmd)
        for p in g:
            if p.tag in ("label", "description"):
                continue
            where = "%s: <%s> %s" % (cmd, p.tag, text(p, "name") or "(no name)")
            if p.tag not in KNOWN:
                fail("%s: not a SlicerExecutionModel parameter type" % where)
                continue
            name, label, desc = text(p, "name"), text(p, "label"), text(p, "description")
            for attr, value in p.attrib.items():
                if attr not in ATTRIBUTES.get(p.tag, set()):
                    fail("%s: attribute %s is not accepted by Slicer's parser on <%s>" % (where, attr, p.tag))
                elif attr in BOOLEAN_ATTRIBUTES and value not in ("true", "false"):
                    fail("%s: %s=\"%s\" must be true or false" % (where, attr, value))
            for child in p:
                if child.tag not in PARAMETER_CHILDREN:
                    fail("%s: <%s> is not an element Slicer's parser knows in a parameter" % (where, child.tag))
            if not re.match(IDENTIFIER, name):
                fail("%s: name must be an identifier" % where)
            if name in names:
                fail("%s: duplicate name" % where)
            names.add(name)
            if not label or not desc:
                fail("%s: label or description missing" % where)
            longflag, flag, index = text(p, "longflag"), text(p, "flag"), text(p, "index")
            if index and (longflag or flag):
                fail("%s: has both an index and a flag" % where)
            # A return parameter (a simple output: Slicer reads it from --returnparameterfile) has no flag.
            is_return = text(p, "channel") == "output" and p.tag in SCALARS | VECTORS | ENUMS | {"boolean", "string"}
            if is_return and (index or longflag or flag):
                fail("%s: a return parameter takes no flag or index" % where)
            if not is_return and not index and not longflag and not flag:
                fail("%s: neither flag, longflag nor index" % where)
            if longflag and not re.match(IDENTIFIER, longflag.lstrip("-")):
                fail("%s: longflag '%s': letters, digits and underscores only, starting with a letter or _"
                     " (Slicer's parser refuses the module otherwise)" % (where, longflag))
            if flag and not re.match(r"^-?[A-Za-z]$", flag):
                fail("%s: flag '%s' must be one letter" % (where, flag))
            for f in (longflag and "--" + longflag, flag and "-" + flag.lstrip("-")):
                if f and f in flags:
                    fail("%s: flag %s used twice" % (where, f))
                if f:
                    flags.add(f)
            if index:
                if not index.isdigit():
                    fail("%s: index '%s' not a non-negative integer" % (where, index))
                else:
                    indices.append(int(index))
            channel = text(p, "channel")
            if p.tag in FILES | POINTS and channel not in ("input", "output"):
                fail("%s: channel must be input or output, got '%s'" % (where, channel))
            if p.tag in NEEDS_EXTENSIONS:
                exts = p.get("fileExtensions", "")
                if not exts or not all(e.startswith(".") for e in exts.split(",")):
                    fail("%s: fileExtensions missing or malformed ('%s')" % (where, exts))
            if p.tag == "image" and p.get("type", "scalar") not in IMAGE_TYPES:
                fail("%s: unknown image type %s" % (where, p.get("type")))
            if p.tag == "geometry" and p.get("type", "model") not in GEOMETRY_TYPES:
                fail("%s: unknown geometry type %s" % (where, p.get("type")))
            if p.tag in POINTS | {"pointfile"} and p.get("coordinateSystem", "ras").lower() not in ("ras", "lps", "ijk"):
                fail("%s: unknown coordinateSystem" % where)
            default = text(p, "default")
            if p.tag in SCALARS:
                try:
                    value = float(default)
                except ValueError:
                    fail("%s: numeric default '%s' missing or not a number" % (where, default))
                    value = None
                if p.tag == "integer" and default and not re.match(r"^-?\d+$", default):
                    fail("%s: integer default '%s'" % (where, default))
                c = p.find("constraints")
                if c is not None:
                    try:
                        lo, hi, step = (float(text(c, t)) for t in ("minimum", "maximum", "step"))
                        if not (lo <= hi and step > 0 and (value is None or lo <= value <= hi)):
                            fail("%s: constraints %g..%g step %g vs default %s" % (where, lo, hi, step, default))
                    except ValueError:
                        fail("%s: constraints need numeric minimum, maximum and step" % where)
            if p.tag == "boolean" and default not in ("true", "false"):
                fail("%s: boolean default must be true or false, got '%s'" % (where, default))
            elements = [e.text.strip() for e in p.findall("element") if e.text]
            if p.tag in ENUMS and (not elements or default not in elements):
                fail("%s: enumeration default '%s' not among %s" % (where, default, elements))
            params.append({"tag": p.tag, "name": name, "longflag": longflag, "flag": flag,
                           "index": int(index) if index.isdigit() else None, "channel": channel,
                           "default": default, "elements": elements,
                           "extensions": p.get("fileExtensions", ""), "is_return": is_return})
    if sorted(indices) != list(range(len(indices))):
        fail("%s: indices %s are not 0..n-1" % (cmd, sorted(indices)))
    return params


def slicer_command(module, params, values):
    """The command line Slicer builds: flagged parameters, then the <index> ones in order."""
    args, positional = [os.path.join(MODULES_DIR, "avm-" + module)], {}
    if any(p["is_return"] for p in params):
        args += ["--returnparameterfile", values["--returnparameterfile"]]
    for p in params:
        if p["is_return"]:
            continue
        v = values[p["name"]]
        if p["index"] is not None:
            positional[p["index"]] = v
            continue
        flag = "--" + p["longflag"] if p["longflag"] else "-" + p["flag"].lstrip("-")
        if p["tag"] == "boolean":
            if v == "true":
                args.append(flag)
        elif v != "":
            args += [flag, v]
    return args + [positional[i] for i in sorted(positional)]


def run(label, args, expect_ok=True):
    r = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=300)
    if expect_ok and r.returncode != 0:
        fail("%s: exit %d\n  %s\n  stderr: %s" % (label, r.returncode, " ".join(args), r.stderr.strip()))
    elif expect_ok and r.stderr.strip():
        fail("%s: wrote to stderr on success (Slicer: completed with errors): %s" % (label, r.stderr.strip()[:300]))
    else:
        print("ok %s: %s" % (label, " ".join(os.path.basename(a) if os.path.isabs(a) else a for a in args)))
    return r


def check_output(label, p, path):
    if not os.path.isfile(path) or os.path.getsize(path) == 0:
        fail("%s: declared output %s (%s) not written" % (label, p["name"], path))
        return
    ext = os.path.splitext(path)[1]
    try:
        if ext == ".feb":
            ET.parse(path)
        elif ext == ".vtp":  # read back by avm itself: a quad mesh with nodes
            r = subprocess.run([AVM, "info", path], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            if r.returncode != 0 or "quad mesh" not in r.stdout:
                raise ValueError(r.stderr.strip() or r.stdout.strip())
        elif ext == ".vtu":  # XML header up to the appended binary data
            head = open(path, "rb").read().split(b"<AppendedData")[0].decode("ascii", "replace")
            m = re.search(r'NumberOfPoints="(\d+)"', head)
            if not head.startswith("<?xml") and not head.startswith("<VTKFile") or not m or int(m.group(1)) <= 0:
                raise ValueError("no VTK unstructured grid with points")
        elif ext == ".json":
            json.load(open(path))
        elif ext == ".jsonl":
            lines = open(path).read().splitlines()
            [json.loads(x) for x in lines]
            if not lines:
                raise ValueError("empty log")
        elif ext == ".inp":
            if "*NODE" not in open(path).read().upper():
                raise ValueError("no *NODE")
    except Exception as e:  # any parse failure is a test failure
        fail("%s: output %s unreadable: %s" % (label, path, e))
        return
    print("   output %s: %s (%d bytes)" % (p["name"], os.path.basename(path), os.path.getsize(path)))


def check_returns(label, returns, path, values):
    """Every return parameter in Slicer's 'name = value' file, typed; measure's agree with its JSON."""
    try:
        got = dict(line.split(" = ", 1) for line in open(path).read().splitlines() if line.strip())
    except (OSError, ValueError) as e:
        fail("%s: return parameter file %s unreadable: %s" % (label, path, e))
        return
    for p in returns:
        v = got.get(p["name"])
        try:
            if v is None:
                raise ValueError("missing")
            if p["tag"] == "boolean" and v not in ("true", "false"):
                raise ValueError(v)
            if p["tag"] in SCALARS:
                float(v)
            if p["tag"] in VECTORS:
                [float(x) for x in v.split(",")]
        except ValueError as e:
            fail("%s: return parameter %s: %s" % (label, p["name"], e))
    extra = set(got) - {p["name"] for p in returns}
    if extra:
        fail("%s: undeclared return parameters %s" % (label, sorted(extra)))
    if "measurementsJson" in values and "annulusAreaDiameter" in got:
        j = json.load(open(values["measurementsJson"]))
        for key, name in (("annulus_area_diameter", "annulusAreaDiameter"), ("stj_diameter", "stjDiameter")):
            if abs(float(got[name]) - j[key]) > 1e-4 * max(1.0, abs(j[key])):
                fail("%s: %s = %s but the JSON says %s" % (label, name, got[name], j[key]))
        heights = [float(x) for x in got["commissureHeights"].split(",")]
        if any(abs(a - b) > 1e-4 * max(1.0, abs(b)) for a, b in zip(heights, j["commissure_height"])):
            fail("%s: commissureHeights %s vs JSON %s" % (label, heights, j["commissure_height"]))
        if (got["closed"] == "true") != bool(j["closed"]):
            fail("%s: closed %s vs JSON %s" % (label, got["closed"], j["closed"]))
    print("   return parameters: %d, consistent with the JSON" % len(returns))


tmp = tempfile.mkdtemp(prefix="avm-slicer-")
try:
    version = subprocess.run([AVM, "--version"], stdout=subprocess.PIPE, text=True).stdout.split()[-1]
    wrappers = sorted(os.listdir(MODULES_DIR)) if os.path.isdir(MODULES_DIR) else []
    if wrappers != sorted("avm-" + m for m in MODULES):
        fail("%s holds %s, expected the four module wrappers" % (MODULES_DIR, wrappers))
    described = {}
    for m in MODULES:
        exe = os.path.join(MODULES_DIR, "avm-" + m)
        if not os.access(exe, os.X_OK):
            fail("%s is not executable" % exe)
            continue
        out = subprocess.run([exe, "--xml"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if out.returncode != 0 or out.stderr:
            fail("avm-%s --xml: exit %d, stderr %r" % (m, out.returncode, out.stderr))
        try:
            root = ET.fromstring(out.stdout)
        except ET.ParseError as e:
            fail("avm-%s --xml: not well-formed XML: %s" % (m, e))
            continue
        with open(os.path.join(SOURCE, "AorticValveMesher", "Cli", "slicer", m + ".xml")) as f:
            if out.stdout != f.read().replace("@AVM_VERSION@", version):
                fail("avm-%s --xml differs from slicer/%s.xml" % (m, m))
        if text(root, "version") != version:
            fail("avm-%s: <version> %s is not avm's %s" % (m, text(root, "version"), version))
        described[m] = check_structure(m, root)
        print("ok avm-%s --xml: well-formed, %d parameters, category '%s', title '%s'" %
              (m, len(described[m]), text(root, "category"), text(root, "title")))

    # A small generated case (with CT for infer).
    subprocess.run([AVM, "synth", "--count", "1", "--seed", "11", "--triangles", "4000", "--out",
                    os.path.join(tmp, "cohort")], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    case = os.path.join(tmp, "cohort", "case_0000")
    templ = os.path.join(os.environ.get("AVM_RESOURCES", os.path.join(SOURCE, "Resources")), "Templates",
                         "avm_template_default.vtp")
    out = lambda name: os.path.join(tmp, name)
    fitted = out("fitted.vtp")
    runs = {  # module -> list of (label, values for every declared parameter)
        "fit": [("fit all parameters", {
            "caseDir": case, "wall": case + "/wall.vtp", "leaflet0": case + "/leaflet0.vtp",
            "leaflet1": case + "/leaflet1.vtp", "leaflet2": case + "/leaflet2.vtp", "curvesDir": case,
            "landmarks": case + "/landmarks.mrk.json", "templateMesh": templ if os.path.exists(templ) else "",
            "outputMesh": fitted, "progressLog": out("fit.jsonl")})],
        "infer": [("infer all parameters", {
            "inputVolume": case + "/ct.nii.gz", "outputMesh": out("predicted.vtp"), "model": "",
            "templateMesh": templ if os.path.exists(templ) else "", "centre": "", "refine": "false"})],
        # Solid hexahedra on the template: the fitted mesh of this coarse case folds at 1.8 mm.
        "export": [("export %s%s" % (fmt, {"inp": " demo_step", "vtu": " solid (template)"}.get(fmt, "")), {
            "inputMesh": templ if fmt == "vtu" else fitted, "outputFile": out("fe." + fmt), "format": fmt,
            "solid": "true" if fmt == "vtu" else "false", "layers": "2", "thickness": "wall=1.8,leaflet=0.4",
            "demoStep": "true" if fmt == "inp" else "false", "pressure": "0.0107"}) for fmt in ("inp", "feb", "vtu")],
        "measure": [("measure all parameters", {
            "inputMesh": fitted, "measurementsJson": out("measures.json"), "contact": "1.0"})],
    }
    # infer's optional inputs get real values in a second run (shipped model, a crop centre, refinement).
    model = os.path.join(os.environ.get("AVM_RESOURCES", os.path.join(SOURCE, "Resources")), "Models",
                         "avm_unetdisp.onnx")
    if os.path.exists(model):
        truth = json.load(open(case + "/truth.json"))
        marks = list(truth["landmarks_lps_mm"].values())  # the crop centre: the landmarks' mean
        centre = [sum(p[i] for p in marks) / len(marks) for i in range(3)]
        runs["infer"].append(("infer with model and centre", dict(runs["infer"][0][1], model=model,
                              outputMesh=out("predicted2.vtp"), refine="true",
                              centre=",".join("%.3f" % c for c in centre))))
    for m in MODULES:
        if m not in described:
            continue
        declared = {p["name"] for p in described[m] if not p["is_return"]}
        returns = [p for p in described[m] if p["is_return"]]
        for label, values in runs[m]:
            if returns:
                values = dict(values)
                values["--returnparameterfile"] = out(m + ".params")
            if set(values) - {"--returnparameterfile"} != declared:
                fail("%s: the test's values %s do not match the declared parameters %s" %
                     (label, sorted(values), sorted(declared)))
                continue
            for p in described[m]:
                if p["tag"] in ENUMS and values[p["name"]] not in p["elements"]:
                    fail("%s: value %s of %s not declared" % (label, values[p["name"]], p["name"]))
            r = run(label, slicer_command(m, described[m], values))
            if r.returncode != 0:
                continue
            if m == "fit" and "<filter-progress>" not in r.stdout:
                fail("fit under Slicer: no <filter-progress> on stdout")
            for p in described[m]:
                if p["channel"] == "output" and not p["is_return"] and values[p["name"]]:
                    check_output(label, p, values[p["name"]])
            if returns:
                check_returns(label, returns, values["--returnparameterfile"], values)
    # Old style still works, and the helper refuses what it must.
    run("export --name style", [AVM, "export", "--mesh", fitted, "--out", out("old.vtu")])
    # Underscore spellings of hyphenated options (as Slicer passes a <longflag>), both forms.
    run("fit --curves_dir=DIR", [os.path.join(MODULES_DIR, "avm-fit"), "--case", case, "--curves_dir=" + case, "--out", out("fit_us.vtp")])
    run("export --demo_step", [os.path.join(MODULES_DIR, "avm-export"), "--mesh", fitted, "--demo_step", "--out", out("us.inp")])
    if os.path.exists(out("us.inp")) and "*STEP" not in open(out("us.inp")).read().upper():
        fail("export --demo_step wrote no *STEP: the underscore spelling was not taken as --demo-step")
    for label, args in (("extra positional", [AVM, "measure", fitted, fitted]),
                        ("unknown option", [AVM, "measure", fitted, "--bogus", "1"]),
                        ("underscore spelling of no option", [AVM, "measure", fitted, "--con_tact", "1"])):
        r = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if r.returncode != 2 or "error" not in r.stderr:
            fail("%s: expected a usage error (exit 2), got %d %r" % (label, r.returncode, r.stderr))
        else:
            print("ok %s refused: %s" % (label, r.stderr.strip()))
finally:
    shutil.rmtree(tmp, ignore_errors=True)

if failures:
    print("%d failure(s)" % len(failures))
    sys.exit(1)
print("all Slicer module checks passed")
