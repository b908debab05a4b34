"""The camera framing of a group of vehicles, against the pinhole projection
(lab.app.framing)."""

from __future__ import annotations

import math

import numpy as np

from lab.app.framing import camera_axes, fit_distance


def test_the_camera_backs_off_until_every_point_is_between_the_panels() -> None:
    """Project each point with the pinhole model and check it lands in the visible band."""
    cam_pos, centre = np.array([1.25, -1.75, 1.75]), np.array([0.0, 0.0, 1.0])
    back, right, up = camera_axes(cam_pos, centre)
    points = centre + np.array([[0.6, 0, 0], [-1.2, 0, 0], [0.0, 0, 0], [-0.6, 0.0, 0.3]])
    fov, aspect, visible = math.radians(50.0), 1440 / 900, (1440 - 720) / 1440
    d = fit_distance(points, centre, back, right, up, fov, aspect, visible, margin=0.0)
    eye = centre + back * d
    for p in points:
        rel = p - eye
        depth = -rel @ back
        x = (rel @ right) / (depth * math.tan(fov / 2) * aspect)
        y = (rel @ up) / (depth * math.tan(fov / 2))
        assert abs(x) <= visible + 1e-9 and abs(y) <= 1.0 + 1e-9
    closer = d * 0.9  # nearer, one of them leaves the band
    eye = centre + back * closer
    xs = [
        abs(((p - eye) @ right) / ((-(p - eye) @ back) * math.tan(fov / 2) * aspect))
        for p in points
    ]
    assert max(xs) > visible
