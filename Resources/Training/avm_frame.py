"""The valve's frame from its template nodes (mirrored in Logic/src/infer/avm_infer_frame.c).

The frame is computed from the wall's crown row (the row that follows the leaflets' attachment
crown; template rows_below = 20, 144 columns; commissures on columns 0, 48, 96):
  axis z  the normal of the least-squares plane through the crown row's nodes, pointing from the
          inflow rim's centroid towards the outflow rim's;
  x       the crown's rotation about z: the phase phi = arg sum_j exp(i (alpha_j - 2 pi j / 144)) of
          the column angles alpha_j (measured about z, right-handed, from an arbitrary in-plane
          direction), so that column 0 (commissure C20) lies near x; y = z cross x.
The template's columns run counter-clockwise about the outflow direction (checked by
check_orientation), so the sum aligns every column with its expected angle.
Returns F (3 x 3, columns x, y, z in LPS) with det +1.

A frame model (train_unetdisp.py --frame; sidecar crop_frame) is trained on crops rotated into each
case's ground-truth frame (crop voxel u at centre + HALF F u) and run behind a first-pass model whose
nodes give F at inference; the crop's centre stays the first pass's own (localised or given).
"""
import numpy as np

WALL_COLUMNS, WALL_ROWS, CROWN_ROW = 144, 41, 20


def crown_rows(nodes):
    w = np.asarray(nodes, dtype=np.float64)[:WALL_COLUMNS * WALL_ROWS].reshape(WALL_ROWS, WALL_COLUMNS, 3)
    return w[CROWN_ROW], w[0], w[WALL_ROWS - 1]


def column_angles(nodes, z):
    crown, _, _ = crown_rows(nodes)
    g = crown.mean(0)
    e1 = np.cross(z, [1.0, 0.0, 0.0])
    if np.linalg.norm(e1) < 0.5:
        e1 = np.cross(z, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(z, e1)
    p = crown - g
    return np.arctan2(p @ e2, p @ e1), e1, e2


def valve_axis(nodes):
    crown, inflow, outflow = crown_rows(nodes)
    q = crown - crown.mean(0)
    _, v = np.linalg.eigh(q.T @ q)
    z = v[:, 0]
    if np.dot(z, outflow.mean(0) - inflow.mean(0)) < 0:
        z = -z
    return z / np.linalg.norm(z)


def valve_frame(nodes):
    z = valve_axis(nodes)
    a, e1, e2 = column_angles(nodes, z)
    j = np.arange(WALL_COLUMNS)
    s = np.exp(1j * (a - 2.0 * np.pi * j / WALL_COLUMNS)).sum()
    phi = np.angle(s)
    x = np.cos(phi) * e1 + np.sin(phi) * e2
    y = np.cross(z, x)
    return np.stack([x, y, z], 1)


def rotation_angle_deg(Fa, Fb):
    """Angle of the rotation between two frames (degrees)."""
    c = (np.trace(Fa.T @ Fb) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def check_orientation(nodes):
    """+1 when the crown's columns run counter-clockwise about the axis (the convention above)."""
    z = valve_axis(nodes)
    a, _, _ = column_angles(nodes, z)
    d = np.angle(np.exp(1j * np.diff(a)))
    return int(np.sign(d.sum()))
