"""ONNX export (opset 11) with the fixes OpenCV 4.6 dnn needs (DESIGN.md): Identity nodes on
constant initializers (PyTorch emits them for InstanceNorm weights) are folded into initializers,
and any other Identity is bypassed."""
import onnx
import torch
from onnx import numpy_helper


def fold_identity(model):
    g = model.graph
    inits = {i.name: i for i in g.initializer}
    rename = {}
    keep = []
    for n in g.node:
        if n.op_type == "Identity":
            src = rename.get(n.input[0], n.input[0])
            if src in inits:
                t = numpy_helper.from_array(numpy_helper.to_array(inits[src]), n.output[0])
                g.initializer.append(t); inits[n.output[0]] = t
            else:
                rename[n.output[0]] = src
            continue
        keep.append(n)
    outputs = {o.name for o in g.output}
    for n in keep:
        for i, name in enumerate(n.input):
            if name in rename:
                n.input[i] = rename[name]
    for o in g.output:
        if o.name in rename:  # an output produced by a bypassed Identity: keep one Identity-free path
            raise RuntimeError("graph output %s is an Identity" % o.name)
    del g.node[:]
    g.node.extend(keep)
    used = {i for n in g.node for i in n.input}
    live = [i for i in g.initializer if i.name in used]
    del g.initializer[:]
    g.initializer.extend(live)
    return model


def export(net, shape, path, input_name, output_name):
    net.eval()
    x = torch.zeros(shape)
    tmp = path + ".raw.onnx"
    with torch.no_grad():
        torch.onnx.export(net, x, tmp, opset_version=11, input_names=[input_name], output_names=[output_name],
                          do_constant_folding=True)
    m = fold_identity(onnx.load(tmp))
    onnx.checker.check_model(m)
    onnx.save(m, path + ".tmp")
    import os
    os.replace(path + ".tmp", path)
    os.remove(tmp)
    ops = sorted({n.op_type for n in m.graph.node})
    return ops
