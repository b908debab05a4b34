"""Framing the camera on a group of vehicles: how far back it must be to see them all.

The 3D canvas lies between the docked panels; what must be seen has to fit it, or the
middle fraction ``visible`` of it. For a pinhole camera looking
along ``-back`` at ``centre`` with vertical field of view ``fov``, a point at offset ``p``
from the centre appears inside the middle fraction ``visible`` of the width if

    |p . right| <= (d - p . back) * tan(fov / 2) * aspect * visible,

and inside the height if ``|p . up| <= (d - p . back) tan(fov / 2)``; :func:`fit_distance`
returns the smallest distance ``d`` that satisfies both for every point. No viser here.
"""

from __future__ import annotations

import math

import numpy as np

#: extra room around the framed points [m] (the vehicles' size and a margin)
FRAME_MARGIN = 0.45


#: the world's up direction (inertial z up)
UP = (0.0, 0.0, 1.0)


def camera_axes(
    position: np.ndarray, look_at: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vectors (back, right, up) of a camera at ``position`` looking at ``look_at``."""
    back = np.asarray(position, dtype=float) - np.asarray(look_at, dtype=float)
    back /= max(float(np.linalg.norm(back)), 1e-9)
    right = np.cross(np.asarray(UP), back)
    n = float(np.linalg.norm(right))
    right = np.array([1.0, 0.0, 0.0]) if n < 1e-9 else right / n
    return back, right, np.cross(back, right)


def fit_distance(
    points: np.ndarray,
    centre: np.ndarray,
    back: np.ndarray,
    right: np.ndarray,
    up: np.ndarray,
    fov: float,
    aspect: float,
    visible: float = 1.0,
    margin: float = FRAME_MARGIN,
) -> float:
    """The camera distance from ``centre`` [m] at which all ``points`` (n, 3) are seen.

    Args:
        points: what must be seen [m] (inertial).
        centre: the point looked at [m].
        back, right, up: the camera's unit axes (:func:`camera_axes`).
        fov: vertical field of view [rad].
        aspect: canvas width / height.
        visible: the uncovered fraction of the canvas width (0..1].
        margin: room kept around each point [m].
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3) - np.asarray(centre, dtype=float)
    t = math.tan(0.5 * fov)
    th, tv = t * aspect * max(visible, 1e-3), t
    depth = p @ back
    need_h = (np.abs(p @ right) + margin) / th + depth
    need_v = (np.abs(p @ up) + margin) / tv + depth
    return float(max(np.max(need_h), np.max(need_v)))
