"""Planar convex contact polygons attached to frames, and their 2-D geometry."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin


@dataclass(frozen=True)
class ConvexPolygon:
    """A planar convex polygon, its vertices given in ``frame`` (a frame name or id;
    ``None`` = world) with its outward ``normal``: pointing out of the object for an
    object's contact surface, pointing up out of the support for an environment one.

    ``contact_frame`` (in ``frame``) has its origin at the vertex centroid and its z axis
    along ``normal``; ``vertices_2d`` are the vertices in that frame's xy plane, counter-
    clockwise about the normal.
    """

    frame: int | str | None
    points: np.ndarray
    normal: np.ndarray | None = None
    name: str = ""
    contact_frame: pin.SE3 = field(init=False, repr=False, compare=False)
    vertices_2d: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        pts = np.array(self.points, dtype=float).reshape(-1, 3)
        if len(pts) < 3:
            raise ValueError(f"polygon {self.name!r}: needs at least 3 points, got {len(pts)}")
        centre = pts.mean(axis=0)
        n = _polygon_normal(pts) if self.normal is None else np.asarray(self.normal, float)
        n = n / np.linalg.norm(n)
        if np.abs((pts - centre) @ n).max() > 1e-6:
            raise ValueError(f"polygon {self.name!r}: points are not in the plane normal to {n}")
        x = pts[0] - centre
        x = x - (x @ n) * n
        x /= np.linalg.norm(x)
        R = np.column_stack((x, np.cross(n, x), n))
        xy = (pts - centre) @ R[:, :2]
        order = np.argsort(np.arctan2(xy[:, 1], xy[:, 0]))
        xy = xy[order]
        if not _is_convex_ccw(xy):
            raise ValueError(f"polygon {self.name!r} is not convex")
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "normal", n)
        object.__setattr__(self, "contact_frame", pin.SE3(R, centre))
        object.__setattr__(self, "vertices_2d", xy)

    @property
    def centre(self) -> np.ndarray:
        return self.contact_frame.translation


def _polygon_normal(pts: np.ndarray) -> np.ndarray:
    c = pts.mean(axis=0)
    n = np.zeros(3)
    for a, b in zip(pts, np.roll(pts, -1, axis=0)):
        n += np.cross(a - c, b - c)
    if np.linalg.norm(n) < 1e-12:
        raise ValueError("degenerate polygon: cannot infer a normal")
    return n


def _is_convex_ccw(xy: np.ndarray) -> bool:
    d = np.roll(xy, -1, axis=0) - xy
    cross = d[:, 0] * np.roll(d, -1, axis=0)[:, 1] - d[:, 1] * np.roll(d, -1, axis=0)[:, 0]
    return bool(np.all(cross > -1e-12))


def outside_offset(vertices: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""``(e, de/dp)`` where :math:`e = p - \Pi(p)` and :math:`\Pi` is the closest point of
    the convex polygon ``vertices`` (2-D, counter-clockwise): zero inside, the outward
    offset outside. Continuous; :math:`de/dp` is :math:`n n^T` off an edge of outward
    normal :math:`n`, :math:`I_2` off a vertex, 0 inside."""
    a = vertices
    d = np.roll(a, -1, axis=0) - a
    w = p - a
    # outward edge normals of a counter-clockwise polygon: (dy, -dx)
    side = d[:, 1] * w[:, 0] - d[:, 0] * w[:, 1]
    if np.all(side <= 0.0):
        return np.zeros(2), np.zeros((2, 2))
    t = np.clip((w * d).sum(axis=1) / (d * d).sum(axis=1), 0.0, 1.0)
    offsets = w - t[:, None] * d
    k = int(np.argmin((offsets * offsets).sum(axis=1)))
    e = offsets[k]
    if 0.0 < t[k] < 1.0:
        n = np.array([d[k, 1], -d[k, 0]]) / np.linalg.norm(d[k])
        return e, np.outer(n, n)
    return e, np.eye(2)
