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
    polygon_2d: Polygon2D = field(init=False, repr=False, compare=False)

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
        object.__setattr__(self, "polygon_2d", Polygon2D(xy))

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


@dataclass(frozen=True)
class Polygon2D:
    """A convex polygon of the plane (counter-clockwise vertices) with its edges
    precomputed, for :meth:`outside_offset`."""

    vertices: np.ndarray
    edges: np.ndarray = field(init=False, repr=False)
    normals: np.ndarray = field(init=False, repr=False)  # outward, unit
    offsets: np.ndarray = field(init=False, repr=False)  # normals . vertices
    inv_len2: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        a = np.asarray(self.vertices, dtype=float)
        d = np.roll(a, -1, axis=0) - a
        n = np.column_stack((d[:, 1], -d[:, 0])) / np.linalg.norm(d, axis=1)[:, None]
        object.__setattr__(self, "vertices", a)
        object.__setattr__(self, "edges", d)
        object.__setattr__(self, "normals", n)
        object.__setattr__(self, "offsets", (n * a).sum(axis=1))
        object.__setattr__(self, "inv_len2", 1.0 / (d * d).sum(axis=1))

    def is_inside(self, p: np.ndarray) -> bool:
        """Whether ``p`` is in the polygon (its boundary included)."""
        # max of a list: numpy's reduction costs ~1 us on a handful of edges
        return max((self.normals @ p - self.offsets).tolist()) <= 0.0

    def outside_offset(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r"""``(e, de/dp)`` where :math:`e = p - \Pi(p)`, :math:`\Pi` the closest point of
        the polygon: zero inside, the outward offset outside. Continuous; :math:`de/dp` is
        :math:`n n^T` off an edge of outward normal :math:`n`, :math:`I_2` off a vertex,
        0 inside."""
        if self.is_inside(p):
            return _ZERO2, _ZERO22
        w = p - self.vertices
        d = self.edges
        t = np.minimum(np.maximum((w * d).sum(axis=1) * self.inv_len2, 0.0), 1.0)
        offsets = w - t[:, None] * d
        k = int(np.argmin((offsets * offsets).sum(axis=1)))
        if 0.0 < t[k] < 1.0:
            n = self.normals[k]
            return offsets[k], np.outer(n, n)
        return offsets[k], _EYE2


_ZERO2 = np.zeros(2)
_ZERO22 = np.zeros((2, 2))
_EYE2 = np.eye(2)
_ZERO2.flags.writeable = _ZERO22.flags.writeable = _EYE2.flags.writeable = False


def outside_offset(vertices: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`Polygon2D.outside_offset` for a polygon given by its vertices."""
    return Polygon2D(vertices).outside_offset(p)
