"""The two networks (PyTorch), written so that OpenCV 4.6 dnn runs their ONNX export.

Only Conv3d (stride 1/2), InstanceNorm3d, LeakyReLU, Concat, Reshape and 4D Resize are used:
no ConvTranspose3d, no 5D Resize. Trilinear x2 upsampling is separable (DESIGN.md): a bilinear
4D resize over (B, C*D, H, W) then a linear resize along D on (B, C, D, H*W) equals torch's
trilinear (align_corners=False) exactly. All shapes are Python ints, so the graph is static.
"""
import torch
import torch.nn as nn
import torch.nn.functional as F


def block(cin, cout, stride=1):
    return nn.Sequential(nn.Conv3d(cin, cout, 3, stride=stride, padding=1), nn.InstanceNorm3d(cout, affine=True),
                         nn.LeakyReLU(0.01, inplace=True))


def up2(x, c, d, h, w):
    """Trilinear x2 of x [B, c, d, h, w] by two 4D resizes (static shapes)."""
    b = x.shape[0] if not torch.onnx.is_in_onnx_export() else 1
    y = x.reshape(b, c * d, h, w)
    y = F.interpolate(y, scale_factor=(2.0, 2.0), mode="bilinear", align_corners=False, recompute_scale_factor=False)
    y = y.reshape(b, c, d, 4 * h * w)
    y = F.interpolate(y, scale_factor=(2.0, 1.0), mode="bilinear", align_corners=False, recompute_scale_factor=False)
    return y.reshape(b, c, 2 * d, 2 * h, 2 * w)


class UNetDisp(nn.Module):
    """3D UNet on a CROP^3 crop -> 3-channel displacement field (crop-normalised units)."""

    def __init__(self, size=48, base=8, levels=3):
        super().__init__()
        self.size, self.levels = size, levels
        ch = [base * 2 ** i for i in range(levels + 1)]
        self.ch = ch
        self.inc = nn.Sequential(block(1, ch[0]), block(ch[0], ch[0]))
        self.down = nn.ModuleList([nn.Sequential(block(ch[i], ch[i + 1], 2), block(ch[i + 1], ch[i + 1]))
                                   for i in range(levels)])
        self.up = nn.ModuleList([nn.Sequential(block(ch[i + 1] + ch[i], ch[i]), block(ch[i], ch[i]))
                                 for i in range(levels)])
        self.head = nn.Conv3d(ch[0], 3, 1)
        nn.init.normal_(self.head.weight, std=1e-3)
        nn.init.zeros_(self.head.bias)

    def forward(self, x):
        skips = [self.inc(x)]
        for d in self.down:
            skips.append(d(skips[-1]))
        y = skips[-1]
        for i in reversed(range(self.levels)):
            s = self.size >> (i + 1)
            y = up2(y, self.ch[i + 1], s, s, s)
            y = self.up[i](torch.cat([y, skips[i]], 1))
        return self.head(y)


class Localiser(nn.Module):
    """LOC^3 whole CT -> HEAT^3 heat map (logits); the centre is its soft-argmax (done outside)."""

    def __init__(self, base=8):
        super().__init__()
        self.net = nn.Sequential(block(1, base), block(base, 2 * base, 2), block(2 * base, 2 * base),
                                 block(2 * base, 4 * base, 2), block(4 * base, 4 * base), block(4 * base, 4 * base),
                                 nn.Conv3d(4 * base, 1, 1))

    def forward(self, x):
        return self.net(x)


def soft_argmax(heat, coords):
    """heat [B,1,h,h,h] logits, coords (h^3, 3) -> (B, 3) expected normalised coordinate."""
    p = torch.softmax(heat.flatten(1), dim=1)
    return p @ coords


def sample_nodes(field, nodes):
    """field [B,3,D,H,W], nodes (B, N, 3) crop-normalised (x=W, y=H, z=D) -> (B, N, 3) trilinear,
    align_corners=True, border clamp (mirrored in C)."""
    g = nodes.reshape(nodes.shape[0], 1, 1, -1, 3)
    s = F.grid_sample(field, g, mode="bilinear", padding_mode="border", align_corners=True)
    return s.reshape(field.shape[0], 3, -1).transpose(1, 2)


def loss_eq1(pred_mm, true_mm, edges):
    """Paper eq. 1: L = 1/Np sum ||v_pred - v_true||^2 + 1/Np sum_i ||sum_{j in N(i)} (v_j - v_i)||^2,
    N(i) the template neighbours (quad edges). pred/true (B, N, 3) in mm; edges (E, 2)."""
    geom = ((pred_mm - true_mm) ** 2).sum(-1).mean()
    a, b = edges[:, 0], edges[:, 1]
    d = pred_mm[:, b] - pred_mm[:, a]                     # v_b - v_a
    lap = torch.zeros_like(pred_mm)
    lap.index_add_(1, a, d)                               # neighbour b of a: + (v_b - v_a)
    lap.index_add_(1, b, -d)                              # neighbour a of b: + (v_a - v_b)
    mc = (lap ** 2).sum(-1).mean()
    return geom + mc, geom, mc
