#!/usr/bin/python3
"""avm infer with a UNet-GCN model (C: OpenCV dnn CNN + C graph convolutions) against PyTorch on
the same input, and refusals of models that do not match.

  /usr/bin/python3 check_unetgcn_vs_torch.py AVM_BINARY

Builds a fixture UNet-GCN (Resources/Training/avm_gcn.py, the shipped configuration, seeded random
weights with randomised norms and biases so every parameter matters) for the shipped template,
exports it with avm_gcn.export_model (ONNX CNN + safetensors + sidecar), makes a small CT, runs
`avm infer --save-crop`, and checks:
  - every predicted node equals PyTorch's UNetGCN (all three blocks) on C's crop within 1e-3 mm,
    and the fixture moves the nodes by millimetres (so the check means something);
  - models whose sidecar, CNN outputs or weights do not match are refused with exit 1, a message
    naming the file and the fault, and no output file: a weight of the wrong shape, a missing
    and an extra tensor, float64 weights, a truncated safetensors file, a CNN without a feature
    output the sidecar names, a CNN whose feature maps have other channel counts, a model for a
    template with other quads or nodes, an unknown format_version, a missing weights file.
"""
import json, os, shutil, struct, sys, tempfile
import numpy as np

import infer_check_common as common  # noqa: E402  (puts Resources/Training on sys.path)
import torch  # noqa: E402
import avm_net_common as C  # noqa: E402
import avm_nets as N  # noqa: E402
import avm_gcn as G  # noqa: E402
import onnx_export  # noqa: E402

CHECKS = common.Checks(sys.argv[1])
check, run = CHECKS.check, CHECKS.run


def randomise(model):
    """Norm affines and biases away from their init, so a wrong index anywhere shows."""
    g = torch.Generator().manual_seed(11)
    with torch.no_grad():
        for mod in model.modules():
            if isinstance(mod, torch.nn.InstanceNorm3d) and mod.affine:
                mod.weight.copy_(1 + 0.2 * torch.randn(mod.weight.shape, generator=g))
                mod.bias.copy_(0.1 * torch.randn(mod.bias.shape, generator=g))
            elif isinstance(mod, torch.nn.Conv3d) and mod.bias is not None:
                mod.bias.copy_(0.05 * torch.randn(mod.bias.shape, generator=g))
            elif isinstance(mod, G.GraphConv):
                mod.b.copy_(0.05 * torch.randn(mod.b.shape, generator=g))


def write_st(path, tensors, dtypes=None):
    """safetensors writer that can lie about dtypes (dtypes: name -> (dtype string, numpy dtype))."""
    header, blobs, off = {}, [], 0
    for name in sorted(tensors):
        dt, npdt = (dtypes or {}).get(name, ("F32", "<f4"))
        a = np.ascontiguousarray(tensors[name], dtype=npdt)
        header[name] = dict(dtype=dt, shape=list(a.shape), data_offsets=[off, off + a.nbytes])
        blobs.append(a.tobytes()); off += a.nbytes
    h = json.dumps(header).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)) + h + b"".join(blobs))


def main():
    torch.set_num_threads(1)
    torch.manual_seed(5)
    d = tempfile.mkdtemp(prefix="avm_unetgcn_check_")
    try:
        templ = os.path.join(d, "template.vtk")
        r = run("template", "--out", templ)
        check(r.returncode == 0, "avm template writes the template")
        pts = C.read_vtk_points(templ)
        quads = C.read_vtk_quads(templ)
        n = pts.shape[0]
        # initial nodes: the template around its centre (crop-normalised), a few at and beyond the border
        u0 = ((pts - pts.mean(0)) / C.HALF * 0.9).astype(np.float32)
        u0[:4] = [[-1, -1, -1], [1, 1, 1], [1.2, -1.3, 0.1], [0.99999, 0, -0.99999]]
        model = G.UNetGCN(C.neighbour_edges(quads), n, size=C.CROP).eval()
        randomise(model)
        G.export_model(model, u0, quads.shape[0], d, "fixture", "fixture_nodes.bin", localiser="fixture_loc.onnx")
        loc = N.Localiser(base=2).eval()
        onnx_export.export(loc, (1, 1, C.LOC, C.LOC, C.LOC), os.path.join(d, "fixture_loc.onnx"), "ct_small", "heat")
        model_path = os.path.join(d, "fixture.onnx")
        meta = json.load(open(os.path.join(d, "fixture.json")))

        ct = common.write_oblique_ct(d, np.random.default_rng(5))  # oblique RAS sform with flips

        out = os.path.join(d, "pred.vtk"); crop_raw = os.path.join(d, "crop.raw")
        r = run("infer", "--ct", ct, "--model", model_path, "--template", templ, "--out", out, "--save-crop", crop_raw)
        check(r.returncode == 0, "avm infer runs the UNet-GCN fixture: " + r.stderr.strip()[-300:])
        if r.returncode != 0:
            return
        centre = np.array(json.load(open(crop_raw + ".json"))["centre_lps_mm"])
        crop_c = np.fromfile(crop_raw, dtype="<f4").reshape(C.CROP, C.CROP, C.CROP)
        with torch.no_grad():
            blocks = model(torch.from_numpy(crop_c)[None, None], torch.from_numpy(u0))
        ref = C.crop_norm_to_lps(blocks[-1][0].double().numpy(), centre)
        pred = C.read_vtk_points(out)
        diff = np.linalg.norm(pred - ref, axis=1)
        move = np.linalg.norm(ref - C.crop_norm_to_lps(u0, centre), axis=1)
        check(diff.max() < 1e-3, "nodes C (OpenCV dnn + C GCN) vs PyTorch: max diff %.2e mm, mean %.2e, over %d nodes "
              "(the fixture moves them %.2f..%.2f mm)" % (diff.max(), diff.mean(), n, move.min(), move.max()))
        check(move.mean() > 1.0, "the fixture moves the nodes (mean %.2f mm)" % move.mean())
        steps = [torch.from_numpy(u0)[None]] + list(blocks)
        step_mm = [float((steps[i + 1] - steps[i]).norm(dim=-1).mean()) * C.HALF for i in range(len(blocks))]
        check(len(blocks) == 3 and min(step_mm) > 0.2, "each of the %d blocks moves the nodes (mean %s mm)"
              % (len(blocks), ", ".join("%.2f" % v for v in step_mm)))

        # ------------------------------------------------------------------ refusals
        tensors = G.read_safetensors(os.path.join(d, "fixture.safetensors"))

        def variant(name, sidecar=None, weights=None, dtypes=None, onnx_from=None, raw_weights=None):
            """A copy of the fixture as NAME.* with the given sidecar changes / weights / CNN."""
            m = json.loads(json.dumps(meta))
            m.update(network=name + ".onnx", gcn_weights=name + ".safetensors")
            if sidecar:
                sidecar(m)
            json.dump(m, open(os.path.join(d, name + ".json"), "w"))
            shutil.copyfile(onnx_from or model_path, os.path.join(d, name + ".onnx"))
            st = os.path.join(d, name + ".safetensors")
            if raw_weights is not None:
                open(st, "wb").write(raw_weights)
            elif weights is not False:
                write_st(st, weights if weights is not None else tensors, dtypes)
            return os.path.join(d, name + ".onnx")

        def refused(path, needles, what):
            CHECKS.refused(ct, templ, path, needles, what, d)

        st = lambda name: os.path.join(d, name + ".safetensors")  # noqa: E731
        w = dict(tensors); w["block0.in.w0"] = tensors["block0.in.w0"][:, :48]
        refused(variant("wshape", weights=w), [st("wshape"), "block0.in.w0", "[99,48]", "[99,64]"],
                "a weight of the wrong shape")
        w = dict(tensors); del w["block2.out.b"]
        refused(variant("wmissing", weights=w), [st("wmissing"), "no tensor \"block2.out.b\""], "a missing tensor")
        w = dict(tensors); w["block3.in.w0"] = np.zeros((2, 2), np.float32)
        refused(variant("wextra", weights=w), [st("wextra"), "block3.in.w0", "not part"], "an extra tensor")
        refused(variant("wf64", dtypes={"block1.res0.a.w1": ("F64", "<f8")}), [st("wf64"), "F64", "F32"],
                "float64 weights")
        raw = open(os.path.join(d, "fixture.safetensors"), "rb").read()
        refused(variant("wtrunc", raw_weights=raw[:-100]), [st("wtrunc"), "outside"], "a truncated safetensors file")
        refused(variant("wjunk", raw_weights=b"\xff" * 64), [st("wjunk"), "header length"], "a file that is not "
                "safetensors")

        def rename_e3(m):
            m["feature_outputs"][0]["name"] = "e4"
            m["gcn"]["blocks"][0]["features"][0] = "e4"
        refused(variant("noout", sidecar=rename_e3), [os.path.join(d, "noout.onnx"), "no output \"e4\""],
                "a CNN without a feature output the sidecar names")
        small = G.UNetGCN(C.neighbour_edges(quads), n, size=C.CROP, base=4).eval()
        G.export_cnn(small.unet, os.path.join(d, "small_cnn.onnx"))
        refused(variant("base4", onnx_from=os.path.join(d, "small_cnn.onnx")),
                [os.path.join(d, "base4.onnx"), "\"e3\" is [1,32,4,4,4]", "[1,64,4,4,4]"],
                "a CNN whose feature maps have other channel counts")
        refused(variant("quads", sidecar=lambda m: m.update(quad_count=m["quad_count"] + 1)),
                [os.path.join(d, "quads.json"), "do not match"], "a model for a template with other quads")
        refused(variant("nodes", sidecar=lambda m: m.update(node_count=m["node_count"] - 1)),
                [os.path.join(d, "nodes.json"), "do not match"], "a model for a template with other nodes")
        refused(variant("version", sidecar=lambda m: m.update(format_version=2)),
                [os.path.join(d, "version.json"), "format_version"], "an unknown format_version")
        refused(variant("hidden", sidecar=lambda m: m["gcn"]["blocks"][1].update(hidden=48)),
                [st("hidden"), "block1.in.w0", "[51,48]"], "a sidecar whose hidden width the weights do not have")
        refused(variant("noweights", weights=False), [st("noweights"), "cannot open"], "a missing weights file")
    finally:
        shutil.rmtree(d, ignore_errors=True)
    CHECKS.finish()

if __name__ == "__main__":
    main()
