#!/usr/bin/python3
"""avm infer (C + OpenCV dnn) against PyTorch on the same input, and model refusals.

  /usr/bin/python3 check_infer_vs_torch.py AVM_BINARY

Builds a tiny fixture model (seeded random weights, displacements of a few mm) for the shipped
template, a small generated CT, runs `avm infer`, and checks:
  - the localiser centre equals PyTorch's soft-argmax on the same resampled CT (1e-3 mm);
  - the C crop equals avm_net_common.crop (1e-4, normalised units);
  - every predicted node equals PyTorch (UNet + grid_sample + mapping) on C's crop (1e-3 mm);
  - a frame model (sidecar crop_frame): its first pass's nodes give the frame as avm_frame.py does
    and its localised centre the crop's centre,
    the crop in that frame equals avm_net_common.crop(..., R), and its nodes equal PyTorch's mapped
    back through R (1e-3 mm); nested, unknown-kind and missing first passes are refused;
  - a coarse + windowed localiser (sidecar "window_mm", "passes", "coarse"; random weights) gives
    PyTorch's centre on avm_net_common's coarse_input / window_input (1e-3 mm);
  - a sidecar whose node count differs from the template, a nodes file of the wrong size, a
    network with the wrong output shape and an .onnx file that is not a model are refused
    (exit 1, a clear message), and no output file is left behind.
"""
import json, os, shutil, sys, tempfile
import numpy as np

import infer_check_common as common  # noqa: E402  (puts Resources/Training on sys.path)
import torch  # noqa: E402
import avm_net_common as C  # noqa: E402
import avm_nets as N  # noqa: E402
import onnx_export  # noqa: E402

CHECKS = common.Checks(sys.argv[1])
check, run = CHECKS.check, CHECKS.run


def write_model(d, name, unet, loc, nodes, **over):
    onnx_export.export(unet, (1, 1, C.CROP, C.CROP, C.CROP), os.path.join(d, name + ".onnx"), "ct_crop", "displacement")
    onnx_export.export(loc, (1, 1, C.LOC, C.LOC, C.LOC), os.path.join(d, name + "_loc.onnx"), "ct_small", "heat")
    nodes.astype("<f4").tofile(os.path.join(d, name + "_nodes.bin"))
    meta = dict(format="avm-unetdisp", format_version=1, network=name + ".onnx", crop_size=C.CROP,
                spacing_mm=C.SPACING, intensity=dict(hu_min=C.HU_MIN, hu_max=C.HU_MAX, hu_outside=C.HU_OUTSIDE),
                node_count=int(nodes.shape[0]), nodes_file=name + "_nodes.bin",
                localiser=dict(network=name + "_loc.onnx", size=C.LOC, heat_size=C.HEAT))
    meta.update(over)
    json.dump(meta, open(os.path.join(d, name + ".json"), "w"))
    return os.path.join(d, name + ".onnx")


def main():
    torch.set_num_threads(1)
    torch.manual_seed(7)
    d = tempfile.mkdtemp(prefix="avm_infer_check_")
    try:
        templ = os.path.join(d, "template.vtk")
        r = run("template", "--out", templ)
        check(r.returncode == 0, "avm template writes the template")
        n = C.read_vtk_points(templ).shape[0]
        rng = np.random.default_rng(7)
        nodes = rng.uniform(-0.8, 0.8, size=(n, 3)).astype(np.float32)
        nodes[:6] = [[-1, -1, -1], [1, 1, 1], [1.2, -1.3, 0.1], [0.99999, 0, -0.99999], [0, 0, 0], [-0.5, 0.25, 1]]
        unet = N.UNetDisp(size=C.CROP, base=4, levels=2).eval()
        with torch.no_grad():
            unet.head.weight.normal_(0, 0.05)
            unet.head.bias.uniform_(-0.02, 0.02)
        loc = N.Localiser(base=2).eval()
        model = write_model(d, "fixture", unet, loc, nodes)

        ct = common.write_oblique_ct(d, rng)

        out = os.path.join(d, "pred.vtk"); crop_raw = os.path.join(d, "crop.raw")
        r = run("infer", "--ct", ct, "--model", model, "--template", templ, "--out", out, "--save-crop", crop_raw)
        check(r.returncode == 0, "avm infer runs the fixture model: " + r.stderr.strip()[-300:])
        if r.returncode != 0:
            return
        centre = np.array(json.load(open(crop_raw + ".json"))["centre_lps_mm"])
        vol, m = C.read_ct_lps(ct)
        with torch.no_grad():
            u = N.soft_argmax(loc(torch.from_numpy(C.localiser_input(vol, m))[None, None]),
                              torch.from_numpy(C.heat_coords()).float())[0].double().numpy()
        c_torch = C.loc_norm_to_lps(u, m, vol.shape)
        check(np.abs(c_torch - centre).max() < 1e-3, "localiser centre C vs PyTorch: max diff %.2e mm"
              % np.abs(c_torch - centre).max())
        crop_c = np.fromfile(crop_raw, dtype="<f4").reshape(C.CROP, C.CROP, C.CROP)
        crop_py = C.crop(vol, m, centre)
        check(np.abs(crop_c - crop_py).max() < 1e-4, "crop + normalisation C vs numpy: max diff %.2e"
              % np.abs(crop_c - crop_py).max())
        with torch.no_grad():
            t = torch.from_numpy(nodes)[None]
            uu = t + N.sample_nodes(unet(torch.from_numpy(crop_c)[None, None]), t)
        ref = C.crop_norm_to_lps(uu[0].double().numpy(), centre)
        pred = C.read_vtk_points(out)
        diff = np.linalg.norm(pred - ref, axis=1).max()
        disp = np.linalg.norm(ref - C.crop_norm_to_lps(nodes, centre), axis=1)
        check(diff < 1e-3, "nodes C (OpenCV dnn) vs PyTorch: max diff %.2e mm over %d nodes (displacements %.2f..%.2f mm)"
              % (diff, n, disp.min(), disp.max()))
        check(disp.mean() > 0.3, "the fixture displaces nodes (mean %.2f mm)" % disp.mean())

        # the windowed localiser with a coarse pass (sidecar window_mm, passes, coarse), against PyTorch
        import train_localisers as TL
        coarse = TL.CoarseLocaliser(base=2).eval()
        win = dict(network="win_loc.onnx", size=C.LOC, heat_size=C.HEAT, window_mm=[40.0, 36.0, 70.0], passes=2,
                   coarse=dict(network="win_coarse.onnx", spacing_mm=TL.COARSE_MM, stride=TL.STRIDE))
        write_model(d, "win", unet, loc, nodes)
        onnx_export.export(loc, (1, 1, C.LOC, C.LOC, C.LOC), os.path.join(d, "win_loc.onnx"), "ct_small", "heat")
        TL.export_dynamic(coarse, os.path.join(d, "win_coarse.onnx"))
        meta = json.load(open(os.path.join(d, "win.json"))); meta["localiser"] = win
        json.dump(meta, open(os.path.join(d, "win.json"), "w"))
        r = run("infer", "--ct", ct, "--model", os.path.join(d, "win.onnx"), "--template", templ, "--out", out,
                "--save-crop", crop_raw)
        check(r.returncode == 0, "avm infer runs a coarse + windowed localiser: " + r.stderr.strip()[-300:])
        if r.returncode == 0:
            c_c = np.array(json.load(open(crop_raw + ".json"))["centre_lps_mm"])
            with torch.no_grad():
                sp, r = TL.COARSE_MM, TL.STRIDE
                x, origin, ncell = C.coarse_input(vol, m, sp, r)
                t = TL.soft_argmax_t(coarse(torch.from_numpy(x)[None, None]), [ncell // r])[0].double().numpy()
                c = origin + sp * (r * t + 0.5 * (r - 1))
                for _ in range(2):
                    xw, mid, w = C.window_input(vol, m, c, win["window_mm"])
                    u = N.soft_argmax(loc(torch.from_numpy(xw)[None, None]),
                                      torch.from_numpy(C.heat_coords()).float())[0].double().numpy()
                    c = mid - w / 2 + (u + 1) / 2 * w
            check(np.abs(c - c_c).max() < 1e-3, "coarse + 2 windowed passes, C vs PyTorch: max diff %.2e mm (centre %s)"
                  % (np.abs(c - c_c).max(), np.round(c_c, 2)))

        # a frame model (sidecar crop_frame): a first pass on nearly the template's own shape (so its crown row
        # has a well-defined plane), then the crop in the frame of its nodes and a second network
        import avm_frame
        tn = C.read_vtk_points(templ)
        fp_nodes = (0.9 * (tn - 0.5 * (tn.min(0) + tn.max(0))) / C.HALF).astype(np.float32)
        write_model(d, "fp", unet, loc, fp_nodes)
        unet2 = N.UNetDisp(size=C.CROP, base=4, levels=2).eval()
        with torch.no_grad():
            unet2.head.weight.normal_(0, 0.05)
            unet2.head.bias.uniform_(-0.02, 0.02)
        write_model(d, "frame", unet2, loc, nodes, crop_frame=dict(kind="valve", first_pass="fp.onnx"))
        meta = json.load(open(os.path.join(d, "frame.json"))); del meta["localiser"]
        json.dump(meta, open(os.path.join(d, "frame.json"), "w"))
        fp_out = os.path.join(d, "fp.vtk")
        r1 = run("infer", "--ct", ct, "--model", os.path.join(d, "fp.onnx"), "--template", templ, "--out", fp_out)
        r = run("infer", "--ct", ct, "--model", os.path.join(d, "frame.onnx"), "--template", templ, "--out", out,
                "--save-crop", crop_raw)
        check(r1.returncode == 0 and r.returncode == 0, "avm infer runs a frame model and its first pass: "
              + (r1.stderr + r.stderr).strip()[-300:])
        if r1.returncode == 0 and r.returncode == 0:
            first = C.read_vtk_points(fp_out)
            R_py = avm_frame.valve_frame(first)
            c_py = centre  # the crop centre is the first pass's own (its localiser is the fixture's: same CT, same net)
            j = json.load(open(crop_raw + ".json"))
            R_c, c_c = np.array(j["frame_rows"]).reshape(3, 3), np.array(j["centre_lps_mm"])
            check(np.abs(R_c - R_py).max() < 1e-9 and np.abs(c_c - c_py).max() < 1e-9,
                  "frame of the first pass's nodes, C vs avm_frame.py: R max diff %.2e; centre = the first pass's localised centre: "
                  "%.2e mm (%.1f deg from LPS)"
                  % (np.abs(R_c - R_py).max(), np.abs(c_c - c_py).max(), avm_frame.rotation_angle_deg(R_c, np.eye(3))))
            crop_c = np.fromfile(crop_raw, dtype="<f4").reshape(C.CROP, C.CROP, C.CROP)
            crop_py = C.crop(vol, m, c_c, R_c)
            check(np.abs(crop_c - crop_py).max() < 1e-4, "frame crop C vs numpy: max diff %.2e" % np.abs(crop_c - crop_py).max())
            with torch.no_grad():
                t = torch.from_numpy(nodes)[None]
                uu = (t + N.sample_nodes(unet2(torch.from_numpy(crop_c)[None, None]), t))[0].double().numpy()
            ref = c_c + C.HALF * uu @ R_c.T
            diff = np.linalg.norm(C.read_vtk_points(out) - ref, axis=1).max()
            check(diff < 1e-3, "frame model nodes C vs PyTorch (mapped back through R): max diff %.2e mm" % diff)

        # re-centring (sidecar recentre_passes): the localised crop's nodes, then the crop again around their
        # bounding-box centre and the nodes again, each pass mirrored in PyTorch
        write_model(d, "rc", unet, loc, nodes, recentre_passes=2)
        r = run("infer", "--ct", ct, "--model", os.path.join(d, "rc.onnx"), "--template", templ, "--out", out,
                "--save-crop", crop_raw)
        check(r.returncode == 0, "avm infer runs a re-centring model: " + r.stderr.strip()[-300:])
        if r.returncode == 0:
            j = json.load(open(crop_raw + ".json"))
            c_py = centre  # the fixture's localiser on the same CT: the plain model's localised centre above
            with torch.no_grad():
                for _ in range(3):  # the localised pass and two re-centred ones
                    t = torch.from_numpy(nodes)[None]
                    crop_t = torch.from_numpy(C.crop(vol, m, c_py).astype(np.float32))[None, None]
                    ref = C.crop_norm_to_lps((t + N.sample_nodes(unet(crop_t), t))[0].double().numpy(), c_py)
                    last_c, c_py = c_py, 0.5 * (ref.min(0) + ref.max(0))
            diff = np.linalg.norm(C.read_vtk_points(out) - ref, axis=1).max()
            check(np.abs(np.array(j["localised_centre_lps_mm"]) - centre).max() < 1e-9
                  and np.abs(np.array(j["centre_lps_mm"]) - last_c).max() < 1e-3 and j["recentre_passes"] == 2,
                  "re-centring: --save-crop's localised centre is the localiser's, its crop centre the second "
                  "re-centred one (%.2e mm from PyTorch's; moved %.2f mm from the localised one)"
                  % (np.abs(np.array(j["centre_lps_mm"]) - last_c).max(), np.linalg.norm(last_c - centre)))
            check(diff < 1e-3 and np.linalg.norm(last_c - centre) > 0.01,
                  "re-centred nodes C vs PyTorch (3 passes): max diff %.2e mm" % diff)

        # refusals
        def refused(model_path, needle, what):
            CHECKS.refused(ct, templ, model_path, [needle], what, d)

        write_model(d, "more", unet, loc, np.concatenate([nodes, nodes[:5]]))
        refused(os.path.join(d, "more.onnx"), "do not match", "a model for another template (node count)")
        write_model(d, "badbin", unet, loc, nodes, node_count=n)
        with open(os.path.join(d, "badbin_nodes.bin"), "ab") as f:
            f.write(b"\0" * 12)
        refused(os.path.join(d, "badbin.onnx"), "expected", "a nodes file of the wrong size")
        two = N.UNetDisp(size=C.CROP, base=4, levels=2).eval()
        two.head = torch.nn.Conv3d(4, 2, 1)
        write_model(d, "twoch", two, loc, nodes)
        refused(os.path.join(d, "twoch.onnx"), "maps [1,1,", "a network with 2 output channels")
        write_model(d, "junk", unet, loc, nodes)
        with open(os.path.join(d, "junk.onnx"), "wb") as f:
            f.write(b"this is not an ONNX model\n" * 10)
        refused(os.path.join(d, "junk.onnx"), "not an ONNX network", "an .onnx file that is not a model")
        meta = json.load(open(os.path.join(d, "win.json"))); meta["localiser"]["window_mm"] = [40.0, 36.0]
        json.dump(meta, open(os.path.join(d, "win.json"), "w"))
        refused(os.path.join(d, "win.onnx"), "window_mm", "a localiser window that is not 3 numbers")
        meta = json.load(open(os.path.join(d, "frame.json")))
        shutil.copy(os.path.join(d, "frame.onnx"), os.path.join(d, "nested.onnx"))
        meta["crop_frame"]["first_pass"] = "nested.onnx"
        json.dump(meta, open(os.path.join(d, "nested.json"), "w"))
        refused(os.path.join(d, "nested.onnx"), "itself a frame model", "a frame model whose first pass is itself (a loop)")
        meta["crop_frame"] = dict(kind="aorta", first_pass="fp.onnx")
        json.dump(meta, open(os.path.join(d, "nested.json"), "w"))
        refused(os.path.join(d, "nested.onnx"), "crop_frame", "a crop_frame of an unknown kind")
        meta["crop_frame"] = dict(kind="valve", first_pass="missing.onnx")
        json.dump(meta, open(os.path.join(d, "nested.json"), "w"))
        refused(os.path.join(d, "nested.onnx"), "missing", "a crop_frame whose first pass is missing")
        for bad, what in ((5, "recentre_passes outside 0..4"), (1.5, "a recentre_passes that is not whole")):
            write_model(d, "rcbad", unet, loc, nodes, recentre_passes=bad)
            refused(os.path.join(d, "rcbad.onnx"), "recentre_passes", "a model with " + what)
        write_model(d, "rcframe", unet2, loc, nodes, crop_frame=dict(kind="valve", first_pass="fp.onnx"), recentre_passes=1)
        refused(os.path.join(d, "rcframe.onnx"), "recentre_passes", "re-centring on a frame model")
        os.remove(os.path.join(d, "junk.json"))
        refused(os.path.join(d, "junk.onnx"), "sidecar", "a model without its sidecar")
    finally:
        shutil.rmtree(d, ignore_errors=True)
    CHECKS.finish()

if __name__ == "__main__":
    main()
