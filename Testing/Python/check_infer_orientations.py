#!/usr/bin/python3
"""The same CT stored in other ways gives the same `avm infer` mesh (patient-space pipeline).

  /usr/bin/python3 check_infer_orientations.py AVM_BINARY MODEL.onnx

One `avm synth` CT (stored in LPS voxel order) is rewritten, the same physical image each time,
as NIfTI in RAS, LAS and LPI order, with the axes permuted (i along S, j along L, k along P),
with a non-LPS sform whose voxel axes are swapped and flipped together, and as a DICOM series
(pydicom; slice files named in reverse order, rows stored posterior to anterior). `avm infer`
with the shipped model must put every node within 0.05 mm of the LPS prediction: these storages
only permute or flip the voxel axes, and the localiser's input and the crop are trilinear
samples at fixed LPS points, which such a change leaves equal (up to float rounding).

An oblique direction (rotated 15 degrees) cannot hold the same image: the voxels are new
samples of it. Two checks cover it:
  - exact: a CT whose HU is a linear function of position is stored obliquely and in LPS
    order; trilinear interpolation reproduces a linear function on any grid, so the crops
    `avm infer --save-crop` writes must agree to 1e-3 HU-normalised units inside the CT;
  - the real CT resampled (trilinear) onto a rotated grid of the same spacing that covers the
    whole original box: the nodes must stay within OBLIQUE_TOL_MM of the LPS prediction on
    average (4x that at most). The bound is not the pipeline's
    error but the cost of resampling the image once: the same CT resampled onto an LPS grid
    shifted by half a voxel (no rotation) moves the nodes by a similar amount, printed beside it.
"""
import os, shutil, sys, tempfile
import numpy as np

import infer_check_common as common  # noqa: E402  (puts Resources/Training on sys.path)
import avm_net_common as C  # noqa: E402
from ct_storage import permuted, resampled, rotation, save_nifti  # noqa: E402

SAME_TOL_MM = 0.05
OBLIQUE_TOL_MM = 0.25  # mean; the max is bounded by 4x that
CHECKS = common.Checks(sys.argv[1])
check, run = CHECKS.check, CHECKS.run


def write_dicom(folder, vol, m):
    """vol (int16 HU) as a CT series: one file per k slice, rows along j, columns along i."""
    import pydicom
    from pydicom.dataset import FileDataset, FileMetaDataset
    from pydicom.uid import ExplicitVRLittleEndian, generate_uid
    os.makedirs(folder)
    sp = np.linalg.norm(m[:3, :3], axis=0)
    d = m[:3, :3] / sp
    series, study = generate_uid(), generate_uid()
    nk = vol.shape[2]
    for k in range(nk):
        meta = FileMetaDataset()
        meta.MediaStorageSOPClassUID = "1.2.840.10008.5.1.4.1.1.2"
        meta.MediaStorageSOPInstanceUID = generate_uid()
        meta.TransferSyntaxUID = ExplicitVRLittleEndian
        ds = FileDataset(None, {}, file_meta=meta, preamble=b"\0" * 128)
        ds.is_little_endian, ds.is_implicit_VR = True, False
        ds.SOPClassUID, ds.SOPInstanceUID = meta.MediaStorageSOPClassUID, meta.MediaStorageSOPInstanceUID
        ds.Modality, ds.StudyInstanceUID, ds.SeriesInstanceUID = "CT", study, series
        ds.InstanceNumber = k + 1
        ds.ImagePositionPatient = [float(x) for x in m[:3, :3] @ np.array([0, 0, k]) + m[:3, 3]]
        ds.ImageOrientationPatient = [float(x) for x in np.concatenate([d[:, 0], d[:, 1]])]
        ds.PixelSpacing = [float(sp[1]), float(sp[0])]  # row spacing (between rows, j), column spacing (i)
        ds.SliceThickness = float(sp[2])
        ds.Rows, ds.Columns = vol.shape[1], vol.shape[0]
        ds.SamplesPerPixel, ds.PhotometricInterpretation = 1, "MONOCHROME2"
        ds.BitsAllocated, ds.BitsStored, ds.HighBit, ds.PixelRepresentation = 16, 16, 15, 1
        ds.RescaleIntercept, ds.RescaleSlope = 0, 1
        ds.PixelData = np.ascontiguousarray(vol[:, :, k].T.astype("<i2")).tobytes()  # [row][column]
        ds.save_as(os.path.join(folder, "slice%04d.dcm" % (nk - 1 - k)), write_like_original=False)


def infer(ct, model, out, extra=()):
    r = run("infer", "--ct", ct, "--model", model, "--out", out, *extra)
    if r.returncode != 0:
        check(False, "avm infer on %s: %s" % (os.path.basename(ct), r.stderr.strip()[-300:]))
        return None
    return C.read_vtk_points(out)


def main():
    model = sys.argv[2]
    d = tempfile.mkdtemp(prefix="avm_orient_check_")
    try:
        r = run("synth", "--count", "1", "--seed", "11", "--out", os.path.join(d, "cohort"))
        check(r.returncode == 0, "avm synth writes one case: " + r.stderr.strip()[-200:])
        vol, m = C.read_ct_lps(os.path.join(d, "cohort", "case_0000", "ct.nii.gz"))
        vol = np.round(vol).astype(np.int16)
        check(np.allclose(m[:3, :3], np.diag(np.diag(m[:3, :3]))) and np.all(np.diag(m[:3, :3]) > 0),
              "the generated CT is stored in LPS order")
        ref = infer(save_nifti(os.path.join(d, "lps.nii.gz"), vol, m), model, os.path.join(d, "lps.vtk"))
        if ref is None:
            return
        variants = {
            "RAS": ((0, 1, 2), (1, 1, 0)), "LAS": ((0, 1, 2), (0, 1, 0)), "LPI": ((0, 1, 2), (0, 0, 1)),
            "permuted SLP": ((2, 0, 1), (0, 0, 0)), "permuted+flipped PIR": ((1, 2, 0), (0, 1, 1)),
        }
        for name, (perm, flips) in variants.items():
            v, mm = permuted(vol, m, perm, flips)
            f = save_nifti(os.path.join(d, "v%d.nii.gz" % len(name)), v, mm)
            p = infer(f, model, os.path.join(d, "v.vtk"))
            if p is not None:
                dist = np.linalg.norm(p - ref, axis=1)
                check(dist.max() < SAME_TOL_MM, "%s: nodes max %.2e mm, mean %.2e mm from the LPS prediction"
                      % (name, dist.max(), dist.mean()))
        # DICOM: rows stored posterior to anterior (j flipped), slice files in reverse order
        v, mm = permuted(vol, m, (0, 1, 2), (0, 1, 0))
        write_dicom(os.path.join(d, "dicom"), v, mm)
        p = infer(os.path.join(d, "dicom"), model, os.path.join(d, "dcm.vtk"))
        if p is not None:
            dist = np.linalg.norm(p - ref, axis=1)
            check(dist.max() < SAME_TOL_MM, "DICOM series: nodes max %.2e mm, mean %.2e mm" % (dist.max(), dist.mean()))

        # oblique, exact: a linear HU field stored obliquely and in LPS order gives the same crop
        g = np.stack(np.meshgrid(*[np.arange(s) for s in vol.shape], indexing="ij"), -1).astype(np.float64)
        lps = g @ m[:3, :3].T + m[:3, 3]
        centre = m[:3, :3] @ ((np.array(vol.shape) - 1) / 2) + m[:3, 3]
        grad = np.array([9.0, -6.0, 7.5]) / 1.5  # HU/mm: the crop's middle half spans about 0.5, unclamped
        lin = lambda x: 300.0 + (x - centre) @ grad  # noqa: E731
        rot = rotation([0.3, -0.5, 0.8], 15.0)
        lin_lps = lin(lps).astype(np.float32)
        _, mo = resampled(vol, m, rot)
        lps_o = g @ mo[:3, :3].T + mo[:3, 3]
        lin_obl = lin(lps_o).astype(np.float32)
        crops = []
        for tag, data, mat in (("lin_lps", lin_lps, m), ("lin_obl", lin_obl, mo)):
            f = save_nifti(os.path.join(d, tag + ".nii"), data, mat)
            raw = os.path.join(d, tag + ".raw")
            r = run("infer", "--ct", f, "--model", model, "--out", os.path.join(d, tag + ".vtk"),
                    "--centre", "%.6f,%.6f,%.6f" % tuple(centre), "--save-crop", raw)
            check(r.returncode == 0, "avm infer --save-crop on the linear CT (%s)" % tag)
            crops.append(np.fromfile(raw, dtype="<f4").reshape(C.CROP, C.CROP, C.CROP) if r.returncode == 0 else None)
        if crops[0] is not None and crops[1] is not None:
            inner = slice(C.CROP // 4, C.CROP - C.CROP // 4)  # well inside both grids
            a, b = crops[0][inner, inner, inner], crops[1][inner, inner, inner]
            check(np.ptp(a) > 0.3 and np.abs(a - b).max() < 1e-3,
                  "oblique 15 deg, linear CT: crops equal to %.1e (normalised; the crop spans %.2f)"
                  % (np.abs(a - b).max(), np.ptp(a)))

        # oblique, the real CT resampled once; against the cost of resampling without rotation
        vo, mo = resampled(vol, m, rot, cover=True)
        p = infer(save_nifti(os.path.join(d, "obl.nii.gz"), vo, mo), model, os.path.join(d, "obl.vtk"))
        vs, ms = resampled(vol, m, np.eye(3), shift_vox=0.5)
        q = infer(save_nifti(os.path.join(d, "shift.nii.gz"), vs, ms), model, os.path.join(d, "shift.vtk"))
        if p is not None and q is not None:
            dist = np.linalg.norm(p - ref, axis=1)
            dq = np.linalg.norm(q - ref, axis=1)
            check(dist.mean() < OBLIQUE_TOL_MM and dist.max() < 4 * OBLIQUE_TOL_MM,
                  "oblique 15 deg (the CT resampled once): nodes mean %.3f mm (max %.3f) from the LPS prediction; "
                  "resampling alone (half-voxel shift, no rotation): mean %.3f mm (max %.3f); bound mean %.2f, max %.2f mm"
                  % (dist.mean(), dist.max(), dq.mean(), dq.max(), OBLIQUE_TOL_MM, 4 * OBLIQUE_TOL_MM))
    finally:
        shutil.rmtree(d, ignore_errors=True)
    CHECKS.finish()


if __name__ == "__main__":
    main()
