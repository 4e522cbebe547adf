"""Where to put meshcat's camera so that a drawn hand fills the view (pure functions, tested without a browser)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidParameterError
from ..typed import GeometryModel, PinModel

#: meshcat 0.3.2's default camera: a three.js PerspectiveCamera with this vertical field of view [deg].
MESHCAT_FOV_DEG = 75.0
#: coal shapes with no extent to frame (an MJCF floor); left out of :func:`hand_points`.
UNBOUNDED_GEOMETRIES = ("Plane", "Halfspace")
#: Viewing direction (from the target towards the eye) in the hand frame, z up.
DEFAULT_DIRECTION = (1.0, 1.3, 0.9)


@dataclass(frozen=True)
class CameraPlacement:
    """A perspective camera looking at ``target`` (the orbit centre) from ``target + eye``, z up, hand frame."""

    target: np.ndarray
    eye: np.ndarray
    near: float
    far: float


def view_basis(direction: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(right, up, back)``: the camera axes for a view from ``direction`` (target -> eye) with z up."""
    back = np.asarray(direction, dtype=float)
    n = np.linalg.norm(back)
    if not (np.isfinite(n) and n > 0):
        raise InvalidParameterError(
            f"viewing direction {back.tolist()!r} must be a non-zero finite vector",
            name="direction",
            value=back.tolist(),
        )
    back = back / n
    hint = np.array([0.0, 0.0, 1.0]) if abs(back[2]) < 0.999 else np.array([0.0, 1.0, 0.0])
    right = np.cross(hint, back)
    right /= np.linalg.norm(right)
    return right, np.cross(back, right), back


def bounds(*point_sets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)``: the axis-aligned box of every finite point of the (N, 3) arrays (InvalidParameterError: none)."""
    pts = [np.asarray(p, dtype=float).reshape(-1, 3) for p in point_sets]
    allp = np.concatenate(pts) if pts else np.empty((0, 3))
    allp = allp[np.isfinite(allp).all(axis=1)]
    if not len(allp):
        raise InvalidParameterError("no finite point to frame", name="points")
    return allp.min(axis=0), allp.max(axis=0)


def box_corners(lo: ArrayLike, hi: ArrayLike) -> np.ndarray:
    """(8, 3) corners of the axis-aligned box ``[lo, hi]``."""
    a, b = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    return np.array([[x, y, z] for x in (a[0], b[0]) for y in (a[1], b[1]) for z in (a[2], b[2])])


def camera_placement(
    points: ArrayLike,
    *,
    direction: ArrayLike = DEFAULT_DIRECTION,
    fov_deg: float = MESHCAT_FOV_DEG,
    aspect: float = 4 / 3,
    fill: float = 0.85,
) -> CameraPlacement:
    """The nearest camera seen from ``direction`` at which every point fits in ``fill`` of the view, image centred.

    The target (the orbit centre) is on the view axis at the points' mid-depth; ``direction`` points from the target to
    the eye, ``fov_deg`` is the vertical field of view, ``aspect`` width / height; non-finite points are ignored. Raises
    InvalidParameterError (no finite point, a zero direction, or a parameter out of range).
    """
    if not (0 < fill <= 1 and 0 < fov_deg < 180 and aspect > 0):
        raise InvalidParameterError(
            f"fill {fill!r}, fov {fov_deg!r} or aspect {aspect!r} out of range "
            "(0 < fill <= 1, 0 < fov < 180, aspect > 0)"
        )
    lo, hi = bounds(np.asarray(points, dtype=float))
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    right, up, back = view_basis(direction)
    k_v = math.tan(math.radians(fov_deg) / 2) * fill
    k_h = k_v * aspect
    size = float(np.linalg.norm(hi - lo))
    a, b, s = pts @ right, pts @ up, pts @ back
    # With the camera at C (axes right, up, back), a point's image is x / (k z) with x = a - C.right and depth
    # z = C.back - s: it fits when C.back >= s + |a - C.right| / k, linear in C. Across one image axis the nearest
    # camera is where the two widest constraints meet, C.back = (max(s + a/k) + max(s - a/k)) / 2.
    depth = max(
        0.5 * (float(np.max(s + a / k_h)) + float(np.max(s - a / k_h))),
        0.5 * (float(np.max(s + b / k_v)) + float(np.max(s - b / k_v))),
    )
    if not depth - float(s.max()) > 1e-12 * max(size, 1e-300):  # a single point, or points along the view axis
        depth = float(s.max()) + (size if size > 0 else 1.0)
    z = depth - s

    def centre(coord: np.ndarray) -> float:
        # The camera offset across the view at which the image's extremes are symmetric: (coord - c) / z has
        # max + min = 0; the sum decreases with c, so bisect between the extreme coordinates.
        lo_c, hi_c = float(coord.min()), float(coord.max())
        for _ in range(200):
            mid = 0.5 * (lo_c + hi_c)
            img = (coord - mid) / z
            if img.max() + img.min() > 0:
                lo_c = mid
            else:
                hi_c = mid
            if hi_c - lo_c <= 1e-15 * max(abs(lo_c), abs(hi_c), 1e-300):
                break
        return 0.5 * (lo_c + hi_c)

    camera = right * centre(a) + up * centre(b) + back * depth
    distance = depth - 0.5 * (float(s.max()) + float(s.min()))  # the orbit centre: mid-depth of the points
    target = camera - distance * back
    closest = float(z.min())
    near = min(distance / 100, 0.5 * closest)
    far = 100 * (distance + size)
    return CameraPlacement(target, distance * back, near, far)


def hand_points(model: PinModel, visual: GeometryModel | None, q: np.ndarray, below: int = 0) -> np.ndarray:
    """(N, 3) frame origins, mesh vertices and primitive box corners of a hand at ``q`` (None ``visual``: frames).

    ``below``: only what joint ``below`` moves (its subtree; 0: everything), e.g. a hand on an arm from its base.
    """
    import pinocchio as pin

    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    moved = {j for j in range(model.njoints) if below in model.supports[j]}
    parts = [np.array([data.oMf[k].translation for k, f in enumerate(model.frames) if f.parentJoint in moved])]
    if visual is not None:
        gdata = visual.createData()
        pin.updateGeometryPlacements(model, data, visual, gdata, q)
        for k, obj in enumerate(visual.geometryObjects):
            geo = obj.geometry
            if type(geo).__name__ in UNBOUNDED_GEOMETRIES or obj.parentJoint not in moved:
                continue
            if hasattr(geo, "vertices") and hasattr(geo, "num_vertices") and geo.num_vertices > 0:
                local = np.asarray(geo.vertices(), dtype=float)
            else:
                geo.computeLocalAABB()
                local = box_corners(geo.aabb_local.min_, geo.aabb_local.max_)
                if not np.all(np.abs(local) < 1e9):  # an unbounded shape of another name
                    continue
            placement = gdata.oMg[k]
            parts.append(local @ np.asarray(placement.rotation).T + np.asarray(placement.translation))
    return np.concatenate(parts)
