#!/usr/bin/python3
"""The training loss (Resources/Training/avm_nets.loss_eq1) is paper eq. 1, checked by explicit
loops on a small quad grid: L = 1/Np sum_i ||p_i - t_i||^2 + 1/Np sum_i ||sum_{j in N(i)} (p_j - p_i)||^2,
N(i) the quad-edge neighbours; and the separable x2 upsampling equals torch's trilinear."""
import os, sys
import numpy as np
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "Resources", "Training"))
import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402
import avm_net_common as C  # noqa: E402
import avm_nets as N  # noqa: E402

rng = np.random.default_rng(3)
nx, ny = 4, 3
quads = np.array([[j * nx + i, j * nx + i + 1, (j + 1) * nx + i + 1, (j + 1) * nx + i]
                  for j in range(ny - 1) for i in range(nx - 1)])
edges = C.neighbour_edges(quads)
n = nx * ny
p = rng.normal(size=(2, n, 3)); t = rng.normal(size=(2, n, 3))
nb = [set() for _ in range(n)]
for q in quads:
    for k in range(4):
        a, b = q[k], q[(k + 1) % 4]
        nb[a].add(b); nb[b].add(a)
geom = np.mean([[np.sum((p[b, i] - t[b, i]) ** 2) for i in range(n)] for b in range(2)])
mc = np.mean([[np.sum(sum(p[b, j] - p[b, i] for j in nb[i]) ** 2) for i in range(n)] for b in range(2)])
L, lg, lm = N.loss_eq1(torch.from_numpy(p), torch.from_numpy(t), torch.from_numpy(edges))
ok = abs(lg.item() - geom) < 1e-9 and abs(lm.item() - mc) < 1e-9 and abs(L.item() - geom - mc) < 1e-9
print("eq. 1: geom %.6f (loops %.6f), mc %.6f (loops %.6f)" % (lg.item(), geom, lm.item(), mc))
x = torch.randn(2, 3, 4, 5, 6, dtype=torch.float64)
up = (N.up2(x, 3, 4, 5, 6) - F.interpolate(x, scale_factor=2, mode="trilinear", align_corners=False)).abs().max().item()
print("separable upsampling vs trilinear: max diff %.1e" % up)
ok = ok and up < 1e-12
print("ok" if ok else "FAIL")
sys.exit(0 if ok else 1)
