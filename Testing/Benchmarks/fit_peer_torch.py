#!/usr/bin/python3
"""Benchmark peer: Algorithm 1 the way a deep-learning lab writes it, in PyTorch with Adam.

Same objective as avm_fit (chamfer to each component's own target + umbrella smoothness,
flatness, aspect ratio and corner angles relative to the template, the grading term along the
leaflet columns in stage 3, boundary pull), with avm_fit's weights and per-quad scaling
(avm_fit_ceres_costs.h), nearest-neighbour chamfer against the target vertices
(torch.cdist, as PyTorch3D-style code does), Adam for every optimisation stage, final
projection onto the nearest target vertex (the paper's wording). Boundary targets are
given (the C benchmark passes its own boundary node positions), which favours the peer.
Usage: fit_peer_torch.py INPUT.bin OUTPUT.bin   (prints JSON timings on stdout)
"""
import json
import os
import sys
import time

import numpy as np
import torch

torch.set_num_threads(2)


def read(path):
    raw = open(path, "rb").read()
    off = 0

    def take(dtype, count):
        nonlocal off
        a = np.frombuffer(raw, dtype=dtype, count=count, offset=off)
        off += a.nbytes
        return a

    n, nq = take(np.int32, 2)
    x0 = take(np.float64, 3 * n).reshape(n, 3)
    quads = take(np.int32, 4 * nq).reshape(nq, 4)
    comp = take(np.int32, nq)
    is_b = take(np.int32, n).astype(bool)
    yb = take(np.float64, 3 * n).reshape(n, 3)
    targets = []
    for _ in range(4):
        (m,) = take(np.int32, 1)
        targets.append(take(np.float64, 3 * m).reshape(m, 3))
    (k,) = take(np.int32, 1)
    lines = take(np.int32, 3 * k).reshape(k, 3)
    return x0, quads, comp, is_b, yb, targets, lines


def nearest(x, pts, chunk=2048):
    out = []
    for i in range(0, x.shape[0], chunk):
        d = torch.cdist(x[i:i + chunk], pts)
        out.append(pts[d.argmin(dim=1)])
    return torch.cat(out)


def main():
    x0, quads, comp, is_b, yb, targets, lines = read(sys.argv[1])
    t_start = time.perf_counter()
    dev = torch.float32
    X0 = torch.tensor(x0, dtype=dev)
    Q = torch.tensor(quads, dtype=torch.long)
    n = X0.shape[0]
    node_comp = np.zeros(n, dtype=np.int64)
    for c in range(4):
        node_comp[np.unique(quads[comp == c])] = c
    B = torch.tensor(is_b)
    YB = torch.tensor(yb, dtype=dev)
    T = [torch.tensor(t, dtype=dev) for t in targets]
    idx = [torch.tensor(np.nonzero(node_comp == c)[0]) for c in range(4)]
    # umbrella neighbours from quad edges
    e = np.concatenate([quads[:, [0, 1]], quads[:, [1, 2]], quads[:, [2, 3]], quads[:, [3, 0]]])
    e = np.unique(np.sort(e, axis=1), axis=0)
    E = torch.tensor(e, dtype=torch.long)
    deg = torch.zeros(n).index_add_(0, E[:, 0], torch.ones(len(e))).index_add_(0, E[:, 1], torch.ones(len(e)))

    def umbrella(X):
        s = torch.zeros_like(X)
        s.index_add_(0, E[:, 0], X[E[:, 1]] - X[E[:, 0]])
        s.index_add_(0, E[:, 1], X[E[:, 0]] - X[E[:, 1]])
        return s / deg[:, None]

    times = {}
    # Stage 1: affine by Adam on boundary pairs.
    t = time.perf_counter()
    A = torch.eye(3, requires_grad=True)
    tr = (YB[B].mean(0) - X0[B].mean(0)).clone().requires_grad_(True)
    opt = torch.optim.Adam([A, tr], lr=0.01)
    for _ in range(300):
        opt.zero_grad()
        loss = ((X0[B] @ A.T + tr - YB[B]) ** 2).sum(1).mean()
        loss.backward()
        opt.step()
    X = (X0 @ A.T + tr).detach()
    times["affine"] = time.perf_counter() - t
    # Stage 2: boundary placed, Laplacian smoothing of the interior displacement.
    t = time.perf_counter()
    Xa = X.clone()
    X[B] = YB[B]
    D = X - Xa
    for _ in range(150):
        D = torch.where(B[:, None], D, D + umbrella(D))
    X = Xa + D
    U0 = umbrella(X)
    times["smoothing"] = time.perf_counter() - t

    def flatness(X):
        a, b, c, d = X[Q[:, 0]], X[Q[:, 1]], X[Q[:, 2]], X[Q[:, 3]]
        nrm = torch.cross(c - a, d - b, dim=1)
        nrm = nrm / (nrm.norm(dim=1, keepdim=True) + 1e-12)
        return (0.5 * ((a - b + c - d) * nrm).sum(1)) ** 2

    # Template references of the aspect, angle and grading terms (avm_fit_ceres_costs.h).
    def corners(X, nrm):
        out_c, out_s = [], []
        for k in range(4):
            p, a, b = X[Q[:, k]], X[Q[:, (k + 1) % 4]] - X[Q[:, k]], X[Q[:, (k + 3) % 4]] - X[Q[:, k]]
            inv = 1.0 / (a.norm(dim=1) * b.norm(dim=1) + 1e-18)
            out_c.append((a * b).sum(1) * inv)
            out_s.append((torch.cross(a, b, dim=1) * nrm).sum(1) * inv)
        return torch.stack(out_c, 1), torch.stack(out_s, 1)

    def quad_normal(X):
        a, b, c, d = X[Q[:, 0]], X[Q[:, 1]], X[Q[:, 2]], X[Q[:, 3]]
        nrm = torch.cross(c - a, d - b, dim=1)
        return nrm / (nrm.norm(dim=1, keepdim=True) + 1e-12)

    def sides(X):
        a, b, c, d = X[Q[:, 0]], X[Q[:, 1]], X[Q[:, 2]], X[Q[:, 3]]
        return (b - a).norm(dim=1) + (c - d).norm(dim=1), (c - b).norm(dim=1) + (d - a).norm(dim=1)

    a0, b0, c0, d0 = X0[Q[:, 0]], X0[Q[:, 1]], X0[Q[:, 2]], X0[Q[:, 3]]
    size2 = 0.5 * torch.cross(c0 - a0, d0 - b0, dim=1).norm(dim=1)  # QuadSize^2
    ref_u, ref_v = sides(X0)
    ref_cos, ref_sin = corners(X0, quad_normal(X0))
    keep = ~(is_b[lines[:, 0]] & is_b[lines[:, 1]] & is_b[lines[:, 2]])
    L = torch.tensor(lines[keep], dtype=torch.long)
    l1 = (X0[L[:, 1]] - X0[L[:, 0]]).norm(dim=1) + 1e-12
    l2 = (X0[L[:, 2]] - X0[L[:, 1]]).norm(dim=1) + 1e-12
    g_size2, g_eps2 = l1 * l2, 1e-6 * l1 * l2
    g_ref = 0.5 * torch.log((l2 * l2 + g_eps2) / (l1 * l1 + g_eps2))

    def aspect(X):
        su, sv = sides(X)
        su, sv = su / ref_u, sv / ref_v
        return 0.5 * size2 * ((su - sv) / (su + sv)) ** 2

    def angle(X, nrm):
        cs, sn = corners(X, nrm)
        return 0.5 * size2 * (((cs - ref_cos) ** 2).sum(1) + ((sn - ref_sin) ** 2).sum(1))

    def grading(X):
        e1 = ((X[L[:, 1]] - X[L[:, 0]]) ** 2).sum(1) + g_eps2
        e2 = ((X[L[:, 2]] - X[L[:, 1]]) ** 2).sum(1) + g_eps2
        return 1.0 * g_size2 * (0.5 * torch.log(e2 / e1) - g_ref) ** 2

    # Stages 3 and 4: Adam on chamfer + regularisers (+ boundary pull and grading in stage 3);
    # the angle term's quad normals are frozen for 50 iterations at a time (avm_fit: per round).
    # Adam iteration counts (a DL lab's 300 + 200); AVM_PEER_ITERS scales them down for a
    # quick run, the per-iteration time is reported either way.
    scale = float(os.environ.get("AVM_PEER_ITERS_SCALE", "1"))
    counts = (("boundary", max(1, int(300 * scale))), ("relaxation", max(1, int(200 * scale))))
    iters_done = {}
    for stage, iters in counts:
        t = time.perf_counter()
        P = X.clone().requires_grad_(True)
        opt = torch.optim.Adam([P], lr=0.01)
        for it in range(iters):
            opt.zero_grad()
            chamfer = 0.0
            for c in range(4):
                pc = P[idx[c]]
                with torch.no_grad():
                    g = nearest(pc, T[c])
                chamfer = chamfer + ((pc - g) ** 2).sum()
            if it % 50 == 0:
                with torch.no_grad():
                    frozen_normal = quad_normal(P)
            loss = (chamfer + 0.05 * ((umbrella(P) - U0) ** 2).sum() + 0.1 * flatness(P).sum() + aspect(P).sum() +
                    angle(P, frozen_normal).sum())
            if stage == "boundary":
                loss = loss + 100.0 * ((P[B] - YB[B]) ** 2).sum() + grading(P).sum()
            loss.backward()
            if stage == "relaxation":
                P.grad[B] = 0
            opt.step()
        X = P.detach()
        if stage == "boundary":
            X[B] = YB[B]
        times[stage] = time.perf_counter() - t
        iters_done[stage] = iters
    # Stage 5: projection onto the nearest target vertex.
    t = time.perf_counter()
    for c in range(4):
        ic = idx[c]
        keep = ~B[ic]
        X[ic[keep]] = nearest(X[ic[keep]], T[c])
    times["projection"] = time.perf_counter() - t
    total = time.perf_counter() - t_start
    X.double().numpy().astype(np.float64).tofile(sys.argv[2])
    print(json.dumps({"peer_seconds": total, "stages": times, "adam_iterations": iters_done, "torch": torch.__version__,
                      "threads": torch.get_num_threads()}))


if __name__ == "__main__":
    main()
