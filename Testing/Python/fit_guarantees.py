"""The fit's guarantees (issue "Fits that hold..."; avm_fit.h), judged from a quad mesh's points and
quads with numpy, for the FE checks: the solid export owes its bars exactly on fits that meet them.

  broken_guarantees(points, quads, components) -> list of what a fit breaks ([] when it meets all)
"""
import numpy as np


def corner_terms(x, q):
    """Per quad and corner: the sine about the quad's diagonal normal, the angle (deg), the edge length."""
    n = np.cross(x[q[:, 2]] - x[q[:, 0]], x[q[:, 3]] - x[q[:, 1]])
    n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    sine, angle, edge = [], [], []
    for k in range(4):
        o = x[q[:, k]]
        e1, e2 = x[q[:, (k + 1) % 4]] - o, x[q[:, (k + 3) % 4]] - o
        l1, l2 = np.linalg.norm(e1, axis=1), np.linalg.norm(e2, axis=1)
        ll = np.maximum(l1 * l2, 1e-300)
        sine.append(np.einsum("ij,ij->i", np.cross(e1, e2), n) / ll)
        angle.append(np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", e1, e2) / ll, -1, 1))))
        edge.append(l1)
    return np.array(sine).T, np.array(angle).T, np.array(edge).T


FOLD_MARGIN = 0.05  # AVM_FIT_FOLD_MARGIN


def node_fold_sines(x, q):
    """Per quad and corner: the corner sine about its node's normal (the unit sum of the diagonal cross
    products of the quads around the node, unsmoothed: the fit's fold definition)."""
    x, q = np.asarray(x, float), np.asarray(q)
    c = np.cross(x[q[:, 2]] - x[q[:, 0]], x[q[:, 3]] - x[q[:, 1]])
    n = np.zeros_like(x)
    for k in range(4):
        np.add.at(n, q[:, k], c)
    n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    out = []
    for k in range(4):
        o = x[q[:, k]]
        e1, e2 = x[q[:, (k + 1) % 4]] - o, x[q[:, (k + 3) % 4]] - o
        ll = np.maximum(np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1), 1e-300)
        out.append(np.einsum("ij,ij->i", np.cross(e1, e2), n[q[:, k]]) / ll)
    return np.array(out).T


def broken_guarantees(x, q, comp):
    sine, angle, edge = corner_terms(np.asarray(x, float), np.asarray(q))
    broken = []
    if (sine <= 0).any():
        broken.append(f"{int((sine <= 0).any(1).sum())} inverted or folded quads")
    fold = node_fold_sines(x, q)
    if (fold < FOLD_MARGIN).any():
        broken.append(f"{int((fold < FOLD_MARGIN).any(1).sum())} quads folded against the node normals "
                      f"(corner sine < {FOLD_MARGIN})")
    in_range = ((angle >= 30) & (angle <= 150)).all(1).mean()
    if in_range < 0.99:
        broken.append(f"{100 * in_range:.2f}% of quads with all corner angles in [30, 150] (< 99%)")
    aspect = edge.max(1) / np.maximum(edge.min(1), 1e-300)
    for c in np.unique(comp):
        med = np.median(aspect[comp == c])
        if med > 1.5:
            broken.append(f"component {c}: median aspect ratio {med:.3f} (> 1.5)")
    return broken
