"""Independent modified-DH forward kinematics, written from the DH tables of docs/method.md only.

Nothing here imports hand_design: the tests compare the package against it.
"""

from __future__ import annotations

import numpy as np

D90 = np.pi / 2


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def trans_x(a: float) -> np.ndarray:
    t = np.eye(4)
    t[0, 3] = a
    return t


def trans_z(d: float) -> np.ndarray:
    t = np.eye(4)
    t[2, 3] = d
    return t


def dh_row(alpha: float, a: float, d: float, theta: float) -> np.ndarray:
    """T_i = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)."""
    return rot_x(alpha) @ trans_x(a) @ rot_z(theta) @ trans_z(d)


def thumb_rows(q, metacarpal, proximal, distal, a0=0.10, a1=0.10):
    q1, q2, q3, q4, q5 = q
    return [
        (0.0, a0, 0.0, q1),
        (-D90, a1, 0.0, q2),
        (D90, metacarpal, 0.0, q3),
        (-D90, 0.0, 0.0, q4),
        (0.0, proximal, 0.0, q5),
        (0.0, distal, 0.0, 0.0),
    ]


def finger_rows(q, proximal, middle, distal, offset, d=0.55):
    q2, q3, q4, q5 = q
    return [
        (D90, 0.0, 0.0, D90),
        (D90, offset, d, q2),
        (-D90, 0.0, 0.0, q3),
        (0.0, proximal, 0.0, q4),
        (0.0, middle, 0.0, q5),
        (0.0, distal, 0.0, 0.0),
    ]


def chain_tip(rows) -> np.ndarray:
    """Product of the rows: the fingertip pose in frame O (4 x 4)."""
    t = np.eye(4)
    for row in rows:
        t = t @ dh_row(*row)
    return t


def chain_frames(rows) -> list[np.ndarray]:
    """Pose of every row's frame in O."""
    t = np.eye(4)
    out = []
    for row in rows:
        t = t @ dh_row(*row)
        out.append(t)
    return out
