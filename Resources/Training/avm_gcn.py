"""UNet-GCN (after Kong et al.'s MeshDeformNet) and the tri-mesh losses of the paper (eqs. 2-4).

The exact forward pass, the file formats and the tensor names are specified in
Resources/Training/GCN_SPEC.md; the C inference in
Logic/ mirrors this file. Summary:

  CNN (ONNX, OpenCV dnn): ct_crop [1,1,32,32,32] -> feature maps e3 [1,64,4^3], d2 [1,32,8^3],
      d1 [1,16,16^3], d0 [1,8,32^3] (the bottleneck and the three decoder levels of a base-8 UNet).
  GCN (C, weights in safetensors): 3 deformation blocks over the template's quad-edge adjacency;
      block b samples its two feature maps trilinearly at the current nodes (align_corners=True,
      border clamp, as avm_nets.sample_nodes), concatenates [u, f_A, f_B], runs graph convolutions
      y = x W0 + mean_{j in N(i)}(x_j) W1 + b and adds disp_scale * (its 3-channel output) to u.
"""
import json, struct
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

import avm_nets as N

FEATURES = ("e3", "d2", "d1", "d0")                # ONNX output names, coarse to fine
BLOCK_FEATURES = (("e3", "d2"), ("d2", "d1"), ("d1", "d0"))
HIDDEN = (64, 32, 16)
RESIDUAL = 1                                        # residual units (two graph convs each) per block
DISP_SCALE = 0.1                                    # crop-normalised units per output unit
SLOPE = 0.01                                        # LeakyReLU negative slope


class UNetFeatures(nn.Module):
    """The UNet of avm_nets.UNetDisp without its head; returns the named multi-scale features."""

    def __init__(self, size=32, base=8, levels=3):
        super().__init__()
        assert levels == 3
        self.size, self.levels = size, levels
        ch = [base * 2 ** i for i in range(levels + 1)]
        self.ch = ch
        self.inc = nn.Sequential(N.block(1, ch[0]), N.block(ch[0], ch[0]))
        self.down = nn.ModuleList([nn.Sequential(N.block(ch[i], ch[i + 1], 2), N.block(ch[i + 1], ch[i + 1]))
                                   for i in range(levels)])
        self.up = nn.ModuleList([nn.Sequential(N.block(ch[i + 1] + ch[i], ch[i]), N.block(ch[i], ch[i]))
                                 for i in range(levels)])

    def channels(self):
        return dict(e3=self.ch[3], d2=self.ch[2], d1=self.ch[1], d0=self.ch[0])

    def forward(self, x):
        skips = [self.inc(x)]
        for d in self.down:
            skips.append(d(skips[-1]))
        y = skips[-1]
        out = {"e3": y}
        for i in reversed(range(self.levels)):
            s = self.size >> (i + 1)
            y = N.up2(y, self.ch[i + 1], s, s, s)
            y = self.up[i](torch.cat([y, skips[i]], 1))
            out["d%d" % i] = y
        return out


class CnnExport(nn.Module):
    """Tuple output (e3, d2, d1, d0) for the ONNX export."""

    def __init__(self, unet):
        super().__init__()
        self.unet = unet

    def forward(self, x):
        f = self.unet(x)
        return tuple(f[k] for k in FEATURES)


class GraphConv(nn.Module):
    """Chebyshev K=1 (MeshDeformNet): y = x W0 + (mean over neighbours of x) W1 + b; W0, W1 [Cin, Cout]."""

    def __init__(self, cin, cout):
        super().__init__()
        self.w0 = nn.Parameter(torch.empty(cin, cout))
        self.w1 = nn.Parameter(torch.empty(cin, cout))
        self.b = nn.Parameter(torch.zeros(cout))
        bound = (6.0 / (2 * cin + cout)) ** 0.5   # Glorot-uniform over the stacked [W0; W1]
        nn.init.uniform_(self.w0, -bound, bound)
        nn.init.uniform_(self.w1, -bound, bound)

    def forward(self, x, nbr_mean):
        if self.w1.shape[1] < self.w1.shape[0]:       # M(x) W1 = M(x W1): aggregate the narrower side
            return x @ self.w0 + nbr_mean(x @ self.w1) + self.b
        return x @ self.w0 + nbr_mean(x) @ self.w1 + self.b


class Block(nn.Module):
    def __init__(self, cin, hidden, residual):
        super().__init__()
        self.inp = GraphConv(cin, hidden)
        self.res = nn.ModuleList([nn.ModuleList([GraphConv(hidden, hidden), GraphConv(hidden, hidden)])
                                  for _ in range(residual)])
        self.out = GraphConv(hidden, 3)

    def forward(self, x, nm):
        h = F.leaky_relu(self.inp(x, nm), SLOPE)
        for a, b in self.res:
            r = F.leaky_relu(a(h, nm), SLOPE)
            h = F.leaky_relu(h + b(r, nm), SLOPE)
        return self.out(h, nm)


class NeighbourMean:
    """x (B, N, C) -> (B, N, C), row i = mean of x_j over the template neighbours j of i (quad edges)."""

    def __init__(self, edges, n):
        e = torch.as_tensor(np.asarray(edges), dtype=torch.long)
        rows = torch.cat([e[:, 0], e[:, 1]])
        cols = torch.cat([e[:, 1], e[:, 0]])
        deg = torch.bincount(rows, minlength=n).float()
        assert float(deg.min()) > 0, "a template node has no neighbour"
        vals = 1.0 / deg[rows]
        self.a = torch.sparse_coo_tensor(torch.stack([rows, cols]), vals, (n, n)).coalesce()
        self.n = n

    def __call__(self, x):
        b, n, c = x.shape
        y = torch.sparse.mm(self.a, x.transpose(0, 1).reshape(n, b * c))
        return y.reshape(n, b, c).transpose(0, 1)


class UNetGCN(nn.Module):
    def __init__(self, edges, n_nodes, size=32, base=8, hidden=HIDDEN, residual=RESIDUAL, disp_scale=DISP_SCALE):
        super().__init__()
        self.unet = UNetFeatures(size, base, 3)
        ch = self.unet.channels()
        self.blocks = nn.ModuleList([Block(3 + sum(ch[k] for k in BLOCK_FEATURES[i]), hidden[i], residual)
                                     for i in range(3)])
        self.nm = NeighbourMean(edges, n_nodes)
        self.disp_scale = disp_scale
        self.hidden, self.residual = tuple(hidden), residual

    def forward(self, x, tmpl):
        """x [B,1,S,S,S], tmpl (N,3) or (B,N,3) crop-normalised -> list of the 3 blocks' nodes (B,N,3)."""
        f = self.unet(x)
        return self.deform(f, tmpl)

    def deform(self, f, tmpl):
        b = next(iter(f.values())).shape[0]
        u = tmpl.expand(b, -1, -1) if tmpl.dim() == 3 else tmpl[None].expand(b, -1, -1)
        outs = []
        for i, blk in enumerate(self.blocks):
            feats = [u] + [sample(f[k], u) for k in BLOCK_FEATURES[i]]
            u = u + self.disp_scale * blk(torch.cat(feats, -1), self.nm)
            outs.append(u)
        return outs


def sample(fmap, nodes):
    """fmap [B,C,D,H,W], nodes (B,N,3) crop-normalised (x=W, y=H, z=D) -> (B,N,C); trilinear,
    align_corners=True, border clamp (avm_nets.sample_nodes for C channels)."""
    g = nodes.reshape(nodes.shape[0], 1, 1, -1, 3)
    s = F.grid_sample(fmap, g, mode="bilinear", padding_mode="border", align_corners=True)
    return s.reshape(fmap.shape[0], fmap.shape[1], -1).transpose(1, 2)


def gcn_tensors(model):
    """name -> float32 numpy array, the safetensors content (names in GCN_SPEC.md)."""
    out = {}
    for i, blk in enumerate(model.blocks):
        convs = [("in", blk.inp)] + [("res%d.%s" % (r, ab), c) for r, pair in enumerate(blk.res)
                                     for ab, c in zip("ab", pair)] + [("out", blk.out)]
        for name, c in convs:
            for p in ("w0", "w1", "b"):
                out["block%d.%s.%s" % (i, name, p)] = getattr(c, p).detach().cpu().numpy().astype("<f4")
    return out


def write_safetensors(path, tensors, metadata=None):
    """safetensors: u64 little-endian header size, JSON header {name: {dtype, shape, data_offsets}},
    then the raw little-endian data (C-order), offsets relative to the end of the header."""
    header, blobs, off = {}, [], 0
    for name in sorted(tensors):
        a = np.ascontiguousarray(tensors[name], dtype="<f4")
        header[name] = dict(dtype="F32", shape=list(a.shape), data_offsets=[off, off + a.nbytes])
        blobs.append(a.tobytes()); off += a.nbytes
    if metadata:
        header["__metadata__"] = {k: str(v) for k, v in metadata.items()}
    h = json.dumps(header, separators=(",", ":")).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as fo:
        fo.write(struct.pack("<Q", len(h))); fo.write(h)
        for bl in blobs:
            fo.write(bl)


def read_safetensors(path):
    b = open(path, "rb").read()
    n = struct.unpack("<Q", b[:8])[0]
    header = json.loads(b[8:8 + n])
    out = {}
    for k, v in header.items():
        if k == "__metadata__":
            continue
        s, e = v["data_offsets"]
        out[k] = np.frombuffer(b[8 + n + s:8 + n + e], dtype="<f4").reshape(v["shape"])
    return out


# ----------------------------------------------------------------------------------------------
# losses

def quad_corner_normals(p, quads):
    """Per-node unit normal from the quad faces (paper eq. 2: (p1 - p) x (p2 - p) with p1, p2 the
    node's two neighbours in the face), summed over the node's faces. p (B,N,3) -> (B,N,3)."""
    n = torch.zeros_like(p)
    for c in range(4):
        i, j, k = quads[:, c], quads[:, (c + 1) % 4], quads[:, (c + 3) % 4]
        cr = torch.cross(p[:, j] - p[:, i], p[:, k] - p[:, i], dim=-1)
        n.index_add_(1, i, cr)
    return n / (n.norm(dim=-1, keepdim=True) + 1e-12)


def nn_sq(a, b, tree=None, shift=None):
    """Squared distance and index of the nearest b for every a: a (N,3), b (M,3). The search is a
    KD-tree (no gradient; `tree` may be a prebuilt cKDTree of b + shift); the distance is recomputed
    from the gathered pair, so its gradient equals that of min_g |a - g|^2 (the nearest point is
    locally constant)."""
    from scipy.spatial import cKDTree
    q = a.detach().cpu().numpy().astype(np.float64)
    if tree is None:
        tree = cKDTree(b.detach().cpu().numpy().astype(np.float64), balanced_tree=False, compact_nodes=False)
    elif shift is not None:
        q = q + shift
    j = torch.from_numpy(tree.query(q)[1]).long()
    return ((a - b[j]) ** 2).sum(-1), j


class TriLoss:
    """Eq. 2 terms on the predicted quad-template nodes against the unstructured target surfaces,
    per component (template component k against target component k), all in mm / mm^2.

      chamfer   mean_p min_g |p-g|^2 + mean_g min_p |g-p|^2        (target: sampled surface points)
      normal    mean_p |n_p - n_g*|^2, n_p the unit quad-corner normal at p, g* the nearest target point
      edge      mean_(p,k) | |p-k|^2 - mu^2 |, mu the component's mean edge length of the initial template
      laplacian mean_p |p - mean_{k in N(p)} k|^2
    Each term is the mean over the four components.
    """

    def __init__(self, quads, edges, comp_of_node, tmpl_mm, nm):
        self.quads = torch.as_tensor(quads, dtype=torch.long)
        e = torch.as_tensor(np.asarray(edges), dtype=torch.long)
        self.edges = e
        comp = torch.as_tensor(comp_of_node, dtype=torch.long)
        self.comp_nodes = [torch.nonzero(comp == k).flatten() for k in range(4)]
        ecomp = comp[e[:, 0]]
        assert torch.equal(ecomp, comp[e[:, 1]]), "an edge crosses components"
        self.comp_edges = [torch.nonzero(ecomp == k).flatten() for k in range(4)]
        t = torch.as_tensor(tmpl_mm, dtype=torch.float32)
        L = (t[e[:, 1]] - t[e[:, 0]]).norm(dim=-1)
        self.mu2 = [float(L[self.comp_edges[k]].mean() ** 2) for k in range(4)]
        self.nm = nm

    def terms(self, p_mm, targets):
        """p_mm (B,N,3); targets: list over the batch of 4 (points (M,3), normals (M,3)[, tree, shift]) in mm
        (tree: a cKDTree of points + shift, prebuilt once per case)."""
        nrm = quad_corner_normals(p_mm, self.quads)
        lap = p_mm - self.nm(p_mm)
        ch = no = ed = la = 0.0
        B = p_mm.shape[0]
        for b in range(B):
            for k in range(4):
                idx = self.comp_nodes[k]
                p = p_mm[b, idx]
                g, gn = targets[b][k][:2]
                tree, shift = targets[b][k][2:] if len(targets[b][k]) > 2 else (None, None)
                d1, j1 = nn_sq(p, g, tree, shift)
                d2, _ = nn_sq(g, p)
                ch = ch + d1.mean() + d2.mean()
                no = no + ((nrm[b, idx] - gn[j1]) ** 2).sum(-1).mean()
                ek = self.edges[self.comp_edges[k]]
                l2 = ((p_mm[b, ek[:, 1]] - p_mm[b, ek[:, 0]]) ** 2).sum(-1)
                ed = ed + (l2 - self.mu2[k]).abs().mean()
                la = la + (lap[b, idx] ** 2).sum(-1).mean()
        s = 1.0 / (4 * B)
        return ch * s, no * s, ed * s, la * s


# MeshDeformNet's loss weights (fkong7/MeshDeformNet README: --weights 0.29336324 0.05 0.46902252
# 0.16859047 for point (Chamfer), Laplacian, normal, edge), used as the lambdas of eq. 3 and as the
# exponents of MeshDeformNet's product form for eq. 4.
LAMBDA = dict(chamfer=0.29336324, laplacian=0.05, normal=0.46902252, edge=0.16859047)


def loss_add(ch, no, ed, la):
    return LAMBDA["chamfer"] * ch + LAMBDA["normal"] * no + LAMBDA["edge"] * ed + LAMBDA["laplacian"] * la


def loss_mul(ch, no, ed, la, eps=1e-6):
    """MeshDeformNet's product form: prod term^lambda (the paper's eq. 4 multiplies the weighted terms;
    MeshDeformNet's code, which the paper follows, raises them to these powers)."""
    return ((ch + eps) ** LAMBDA["chamfer"] * (no + eps) ** LAMBDA["normal"] * (ed + eps) ** LAMBDA["edge"]
            * (la + eps) ** LAMBDA["laplacian"])


# ----------------------------------------------------------------------------------------------
# export (GCN_SPEC.md)

def export_cnn(unet, path):
    """ONNX opset 11, input ct_crop [1,1,S,S,S], outputs e3 d2 d1 d0; Identity folded for OpenCV 4.6."""
    import os, onnx
    import onnx_export
    m = CnnExport(unet).eval()
    x = torch.zeros(1, 1, unet.size, unet.size, unet.size)
    tmp = path + ".raw.onnx"
    with torch.no_grad():
        torch.onnx.export(m, x, tmp, opset_version=11, input_names=["ct_crop"], output_names=list(FEATURES),
                          do_constant_folding=True)
    g = onnx_export.fold_identity(onnx.load(tmp))
    onnx.checker.check_model(g)
    onnx.save(g, path + ".tmp")
    os.replace(path + ".tmp", path)
    os.remove(tmp)
    return sorted({n.op_type for n in g.graph.node})


def export_model(model, tmpl_np, n_quads, out_dir, stem, nodes_file, extra=None, localiser="avm_localiser.onnx"):
    """Writes out_dir/{stem}.onnx, {stem}.safetensors, {stem}.json (+ nodes_file if missing)."""
    import os
    import avm_net_common as C
    model.eval()
    ops = export_cnn(model.unet, os.path.join(out_dir, stem + ".onnx"))
    write_safetensors(os.path.join(out_dir, stem + ".safetensors"), gcn_tensors(model),
                      dict(format="avm-unetgcn-gcn", format_version=1))
    np.ascontiguousarray(tmpl_np, dtype="<f4").tofile(os.path.join(out_dir, nodes_file))
    ch = model.unet.channels()
    meta = dict(format="avm-unetgcn", format_version=1, architecture="unet-gcn",
                network=stem + ".onnx", input="ct_crop",
                feature_outputs=[dict(name=k, channels=ch[k], size=model.unet.size >> (3 if k == "e3" else int(k[1])))
                                 for k in FEATURES],
                gcn_weights=stem + ".safetensors",
                gcn=dict(blocks=[dict(features=list(BLOCK_FEATURES[i]), hidden=model.hidden[i],
                                      residual_units=model.residual) for i in range(3)],
                         graph_conv="y = x W0 + mean_{j in N(i)}(x_j) W1 + b", activation="leaky_relu",
                         negative_slope=SLOPE, disp_scale=model.disp_scale,
                         input_order="u (3), then the block's feature maps in the listed order",
                         sampling="trilinear, align_corners=True, border clamp, (x,y,z)=(W,H,D)"),
                adjacency="template_quad_edges",
                crop_size=C.CROP, spacing_mm=C.SPACING,
                intensity=dict(hu_min=C.HU_MIN, hu_max=C.HU_MAX, hu_outside=C.HU_OUTSIDE,
                               formula="clamp((hu-hu_min)/(hu_max-hu_min),0,1)*2-1"),
                node_count=int(tmpl_np.shape[0]), quad_count=int(n_quads), nodes_file=nodes_file,
                node_units="crop-normalised: mm = centre + value * spacing_mm * (crop_size-1)/2",
                localiser=dict(network=localiser, input="ct_small", output="heat", size=C.LOC, heat_size=C.HEAT),
                onnx_ops=ops)
    if extra:
        meta.update(extra)
    p = os.path.join(out_dir, stem + ".json")
    with open(p + ".tmp", "w") as f:
        json.dump(meta, f, indent=2)
    os.replace(p + ".tmp", p)
    return meta
