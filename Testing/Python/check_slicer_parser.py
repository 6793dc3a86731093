#!/usr/bin/python3
"""3D Slicer's own CLI description parser accepts every avm module.

Slicer lists a CLI module only when SlicerExecutionModel's ModuleDescriptionParser accepts the
description the module prints with --xml. `semcheck FILE.xml` runs exactly that parser (exit 0 and
"ok: title '...' ... parameters N"). For each of the four modules this test
1. writes `avm-<module> --xml` to a file and has the parser read it: it must be accepted, with as
   many parameters as the description declares (the set check_slicer_modules runs the modules with);
2. proves the checker can refuse: the same description with one longflag respelt "curves-dir" style
   (a hyphen, which Slicer's parser forbids) must be refused.
Without semcheck (not on PATH, no AVM_SEMCHECK_EXECUTABLE) the test exits 77: ctest reports it
skipped, not passed.
usage: check_slicer_parser.py AVM [SEMCHECK]
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

AVM = os.path.abspath(sys.argv[1])
semcheck = sys.argv[2] if len(sys.argv) > 2 and sys.argv[2] and os.path.exists(sys.argv[2]) else shutil.which("semcheck")
if not semcheck:
    print("SKIP: Slicer's description parser (semcheck) is not installed: not on PATH, no AVM_SEMCHECK_EXECUTABLE")
    sys.exit(77)
MODULES_DIR = os.path.join(os.path.dirname(AVM), "slicer-modules")
MODULES = ["fit", "infer", "export", "measure"]
failures = []


def fail(msg):
    failures.append(msg)
    print("FAIL:", msg)


def parse(path):
    r = subprocess.run([semcheck, path], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=60)
    return r.returncode, (r.stdout + r.stderr).strip()


tmp = tempfile.mkdtemp(prefix="avm-semcheck-")
try:
    print("parser:", semcheck)
    for m in MODULES:
        exe = os.path.join(MODULES_DIR, "avm-" + m)
        out = subprocess.run([exe, "--xml"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if out.returncode != 0:
            fail("avm-%s --xml: exit %d %s" % (m, out.returncode, out.stderr.strip()))
            continue
        path = os.path.join(tmp, m + ".xml")
        with open(path, "w") as f:
            f.write(out.stdout)
        root = ET.fromstring(out.stdout)
        declared = [p for g in root.findall("parameters") for p in g if p.tag not in ("label", "description")]
        code, said = parse(path)
        if code != 0:
            fail("avm-%s: Slicer's parser refuses the description: %s" % (m, said))
            continue
        got = re.search(r"parameters (\d+)", said)
        if not got or int(got.group(1)) != len(declared):
            fail("avm-%s: the parser read %s parameters, the description declares %d" %
                 (m, got.group(1) if got else "?", len(declared)))
            continue
        print("ok avm-%s: %s" % (m, said))
        # Negative control: a hyphenated longflag must be refused (the fault Slicer had with us).
        flags = [p.find("longflag") for p in declared if p.find("longflag") is not None]
        if flags:
            flags[0].text = "bad-" + flags[0].text.strip()
            bad = os.path.join(tmp, m + "_bad.xml")
            ET.ElementTree(root).write(bad, encoding="utf-8", xml_declaration=True)
            code, said = parse(bad)
            if code == 0:
                fail("avm-%s: the parser accepted a longflag with a hyphen (%s): the checker proves nothing" %
                     (m, flags[0].text))
            else:
                reason = [line for line in said.splitlines() if "Error" in line] or said.splitlines()
                print("   a hyphenated longflag is refused, as it must be: %s" % reason[0][:200])
finally:
    shutil.rmtree(tmp, ignore_errors=True)

if failures:
    print("%d failure(s)" % len(failures))
    sys.exit(1)
print("Slicer's parser accepts all %d module descriptions" % len(MODULES))
