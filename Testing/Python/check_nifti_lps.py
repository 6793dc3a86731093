#!/usr/bin/python3
"""Independent check of our NIfTI geometry against nibabel (which works in RAS), both ways:

  written: files avm_volume_write() makes must put every voxel, through the sform and the
           qform alike, where the C side's LPS geometry says, and hold its values;
  read:    files nibabel makes (qform only, sform only, left-handed index frames, scl_slope
           and scl_inter) must be read by avm_volume_read() with the positions and the
           calibrated values nibabel gives.

usage: check_nifti_lps.py PATH/TO/io_nifti_fixture
"""
import json
import math
import struct
import subprocess
import sys
import tempfile

import nibabel
import numpy

LPS_FROM_RAS = numpy.diag([-1.0, -1.0, 1.0, 1.0])  # its own inverse


def run_fixture(fixture, *args):
    out = subprocess.run([fixture, *args], check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def expected_ras_affine(geometry):
    affine = numpy.eye(4)
    affine[:3, :3] = numpy.array(geometry["direction"]).reshape(3, 3) @ numpy.diag(geometry["spacing"])
    affine[:3, 3] = geometry["origin"]
    return LPS_FROM_RAS @ affine


def check_written(fixture, case, folder):
    path = f"{folder}/written_{case}.nii.gz"
    geometry = run_fixture(fixture, "write", path, case)
    image = nibabel.load(path)
    failures = []
    want = expected_ras_affine(geometry)
    for name, (affine, code) in (("sform", image.get_sform(coded=True)), ("qform", image.get_qform(coded=True))):
        if affine is None or code <= 0:
            failures.append(f"written {case}: {name} missing (code {code})")
        elif not numpy.allclose(affine, want, atol=1e-4):
            failures.append(f"written {case}: {name} (code {code})\n{affine}\nexpected\n{want}")
    if list(image.shape) != [int(x) for x in geometry["dims"]]:
        failures.append(f"written {case}: shape {image.shape}, expected {geometry['dims']}")
    data = numpy.asanyarray(image.dataobj)
    for sample in geometry["samples"]:
        i, j, k = (int(x) for x in sample["ijk"])
        lps = (LPS_FROM_RAS @ image.affine @ [i, j, k, 1.0])[:3]
        if not numpy.allclose(lps, sample["lps"], atol=1e-4):
            failures.append(f"written {case}: voxel {i, j, k} at LPS {lps}, C says {sample['lps']}")
        if float(data[i, j, k]) != sample["value"]:
            failures.append(f"written {case}: voxel {i, j, k} holds {data[i, j, k]}, C wrote {sample['value']}")
    return failures


def rotation(z_degrees, x_degrees):
    a, b = math.radians(z_degrees), math.radians(x_degrees)
    rz = numpy.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    rx = numpy.array([[1, 0, 0], [0, math.cos(b), -math.sin(b)], [0, math.sin(b), math.cos(b)]])
    return rz @ rx


def nibabel_file(path, affine, qform_code, sform_code, slope, inter):
    shape = (6, 5, 4)
    i, j, k = numpy.indices(shape)
    data = (100 * i + 10 * j + k).astype(numpy.int16)
    image = nibabel.Nifti1Image(data, None)
    image.set_qform(affine if qform_code else None, code=qform_code)
    image.set_sform(affine if sform_code else None, code=sform_code)
    nibabel.save(image, path)
    # nibabel resets scl_slope/scl_inter for arrays that need no scaling; set them in place
    # (offsets 112 and 116 of the NIfTI-1 header).
    with open(path, "r+b") as f:
        f.seek(112)
        f.write(struct.pack("<ff", slope, inter))
    return shape


def check_read(fixture, case, affine, qform_code, sform_code, folder):
    path = f"{folder}/nibabel_{case}.nii"
    shape = nibabel_file(path, affine, qform_code, sform_code, 2.0, -1024.0)
    image = nibabel.load(path)
    data = numpy.asanyarray(image.dataobj)  # calibrated by nibabel
    indices = [(0, 0, 0), (5, 0, 0), (0, 4, 0), (0, 0, 3), (5, 4, 3), (2, 3, 1)]
    args = [str(x) for ijk in indices for x in ijk]
    got = run_fixture(fixture, "read", path, *args)
    failures = []
    if [int(x) for x in got["dims"]] != list(shape):
        failures.append(f"read {case}: dims {got['dims']}, expected {list(shape)}")
        return failures
    for sample, (i, j, k) in zip(got["samples"], indices):
        lps = (LPS_FROM_RAS @ image.affine @ [i, j, k, 1.0])[:3]
        if not numpy.allclose(lps, sample["lps"], atol=1e-4):
            failures.append(f"read {case}: voxel {i, j, k} at LPS {sample['lps']}, nibabel says {lps}")
        if float(data[i, j, k]) != sample["value"]:
            failures.append(f"read {case}: voxel {i, j, k} reads {sample['value']}, nibabel says {data[i, j, k]}")
    return failures


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    fixture = sys.argv[1]
    right = numpy.eye(4)
    right[:3, :3] = rotation(30, 20) @ numpy.diag([0.7, 0.8, 1.5])
    right[:3, 3] = [12.5, -30.25, 100.0]
    left = right.copy()
    left[:3, 2] *= -1  # a left-handed index frame: qfac -1, or an sform with negative determinant
    failures = []
    with tempfile.TemporaryDirectory() as folder:
        for case in ("rotated", "mirrored"):
            failures += check_written(fixture, case, folder)
        for case, affine, qcode, scode in (("both", right, 1, 1), ("qform_left", left, 1, 0),
                                           ("sform_left", left, 0, 2), ("both_left", left, 1, 2)):
            failures += check_read(fixture, case, affine, qcode, scode, folder)
    for failure in failures:
        print("FAIL:", failure)
    if not failures:
        print("NIfTI geometry and values agree with nibabel (written: 2 cases, read: 4 cases)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
