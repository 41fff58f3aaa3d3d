"""Plane geometry of the pool: circles, boxes, polygons, ray casting and signed distances.

Everything is in the pool's top-view world frame (m): x along the pool's length, y along its
width, the origin at a corner, angles counter-clockwise from +x. Every shape answers the same
three questions, vectorised over many rays or points:

* :meth:`ray` — how far along each ray (origin, unit direction) the shape's boundary is first
  met from outside (``inf`` if never);
* :meth:`signed_distance` — the distance from each point to the boundary, negative inside,
  and the outward unit normal at the nearest boundary point;
* :meth:`bounds` — the axis-aligned bounding box.

The pool itself is a :class:`Container`: its "inside" is the water, so its signed distance is
negative *outside* the walls and its rays hit the wall from within.

Examples
--------
>>> import numpy as np
>>> c = Circle(1.0, 0.0, 0.25)
>>> float(c.ray(np.array([[0.0, 0.0]]), np.array([[1.0, 0.0]]))[0])
0.75
>>> d, n = c.signed_distance(np.array([[1.0, 0.5]]))
>>> float(d[0]), n[0].tolist()
(0.25, [0.0, 1.0])
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from caranx import _validate as v
from caranx.errors import ParameterError

__all__ = [
    "SHAPES",
    "Box",
    "Circle",
    "Container",
    "Polygon",
    "Shape",
    "ray_segments",
    "shapes_overlap",
]

_EPS = 1e-12


def _as_rays(origins: Any, directions: Any) -> tuple[np.ndarray, np.ndarray]:
    o = np.atleast_2d(np.asarray(origins, dtype=float))
    d = np.atleast_2d(np.asarray(directions, dtype=float))
    o, d = np.broadcast_arrays(o, d)
    return o, d


def ray_segments(origins: Any, directions: Any, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance along each ray to the nearest of the segments ``a[k] -> b[k]``.

    Parameters
    ----------
    origins, directions : array_like, shape (R, 2)
        Ray origins (m) and unit directions.
    a, b : ndarray, shape (K, 2)
        Segment end points (m).

    Returns
    -------
    ndarray, shape (R,)
        Distance (m) to the first hit with ``t >= 0``, ``inf`` where a ray misses them all.
    """
    o, d = _as_rays(origins, directions)
    e = b - a  # (K, 2)
    # o + t d = a + s e  ->  [d, -e] [t, s]^T = a - o
    den = d[:, None, 0] * (-e[None, :, 1]) - d[:, None, 1] * (-e[None, :, 0])  # (R, K)
    r = a[None, :, :] - o[:, None, :]  # (R, K, 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (r[..., 0] * (-e[None, :, 1]) - r[..., 1] * (-e[None, :, 0])) / den
        s = (d[:, None, 0] * r[..., 1] - d[:, None, 1] * r[..., 0]) / den
    ok = (np.abs(den) > _EPS) & (t >= -1e-12) & (s >= -1e-12) & (s <= 1 + 1e-12)
    t = np.where(ok, np.maximum(t, 0.0), np.inf)
    return t.min(axis=1) if t.shape[1] else np.full(o.shape[0], np.inf)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distances (P, K) from points (P, 2) to segments (K, 2), and the nearest points."""
    e = b - a
    ee = np.einsum("kj,kj->k", e, e)
    w = p[:, None, :] - a[None, :, :]
    s = np.clip(np.einsum("pkj,kj->pk", w, e) / np.maximum(ee, _EPS), 0.0, 1.0)
    near = a[None, :, :] + s[..., None] * e[None, :, :]
    dist = np.linalg.norm(p[:, None, :] - near, axis=-1)
    return dist, near


def _point_in_polygon(p: np.ndarray, verts: np.ndarray) -> np.ndarray:
    """Even-odd rule; points (P, 2), vertices (K, 2) -> bool (P,)."""
    x, y = p[:, 0:1], p[:, 1:2]
    xa, ya = verts[:, 0], verts[:, 1]
    xb, yb = np.roll(xa, -1), np.roll(ya, -1)
    crosses = (ya > y) != (yb > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xi = xa + (y - ya) * (xb - xa) / (yb - ya)
    return np.count_nonzero(crosses & (x < xi), axis=1) % 2 == 1


def _segments_intersect(a1: np.ndarray, b1: np.ndarray, a2: np.ndarray, b2: np.ndarray) -> bool:
    """Whether any segment of set 1 (K, 2) properly or touchingly crosses any of set 2 (L, 2)."""

    def orient(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (
            r[..., 0] - p[..., 0]
        )

    A1, B1 = a1[:, None, :], b1[:, None, :]
    A2, B2 = a2[None, :, :], b2[None, :, :]
    o1 = orient(A1, B1, A2)
    o2 = orient(A1, B1, B2)
    o3 = orient(A2, B2, A1)
    o4 = orient(A2, B2, B1)
    return bool(np.any((o1 * o2 <= 0) & (o3 * o4 <= 0)))


@dataclass(frozen=True)
class Circle:
    """A round obstacle (a pillar, a pipe seen from above).

    Parameters
    ----------
    x_m, y_m : float
        Centre (m).
    radius_m : float
        Radius (m), > 0.
    """

    x_m: float
    y_m: float
    radius_m: float
    kind: str = field(default="circle", init=False, repr=False)

    def __post_init__(self) -> None:
        v.finite("circle.x_m", self.x_m, "m")
        v.finite("circle.y_m", self.y_m, "m")
        v.positive("circle.radius_m", self.radius_m, "m")

    @property
    def centre(self) -> np.ndarray:
        """Centre, shape (2,), m."""
        return np.array([self.x_m, self.y_m])

    def ray(self, origins: Any, directions: Any) -> np.ndarray:
        """Distance (m) along each ray to the circle, shape (R,); inf where it misses."""
        o, d = _as_rays(origins, directions)
        m = o - self.centre
        b = np.einsum("rj,rj->r", m, d)
        c = np.einsum("rj,rj->r", m, m) - self.radius_m**2
        disc = b * b - c
        root = np.sqrt(np.maximum(disc, 0.0))
        t0, t1 = -b - root, -b + root
        t = np.where(c <= 0, 0.0, np.where(t0 >= 0, t0, np.inf))  # origin inside -> 0
        t = np.where((disc < 0) | (t1 < 0), np.inf, t)
        return np.where(c <= 0, 0.0, t)

    def signed_distance(self, points: Any) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance (m, negative inside), shape (P,), and outward normals, (P, 2)."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        r = p - self.centre
        n = np.linalg.norm(r, axis=1)
        normal = np.where(n[:, None] > _EPS, r / np.maximum(n, _EPS)[:, None], [1.0, 0.0])
        return n - self.radius_m, normal

    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max), m."""
        r = self.radius_m
        return (self.x_m - r, self.y_m - r, self.x_m + r, self.y_m + r)

    def to_dict(self) -> dict[str, Any]:
        """TOML form."""
        return {"kind": "circle", "x_m": self.x_m, "y_m": self.y_m, "radius_m": self.radius_m}


@dataclass(frozen=True)
class Polygon:
    """A simple polygon obstacle, vertices in order (either orientation).

    Parameters
    ----------
    points_m : tuple of (x, y)
        At least three vertices (m); the polygon must not cross itself.
    """

    points_m: tuple[tuple[float, float], ...]
    kind: str = field(default="polygon", init=False, repr=False)

    def __post_init__(self) -> None:
        pts = []
        for i, p in enumerate(self.points_m):
            xy = v.float_tuple(f"polygon.points_m[{i}]", p, "m")
            if len(xy) != 2:
                raise ParameterError(
                    f"polygon.points_m[{i}] must be an (x, y) pair in m, got {list(p)!r}"
                )
            pts.append(xy)
        if len(pts) < 3:
            raise ParameterError(f"polygon.points_m needs at least 3 vertices, got {len(pts)}")
        object.__setattr__(self, "points_m", tuple(pts))
        verts = self.vertices
        area = 0.5 * float(
            np.sum(verts[:, 0] * np.roll(verts[:, 1], -1) - np.roll(verts[:, 0], -1) * verts[:, 1])
        )
        if abs(area) < 1e-9:
            raise ParameterError(f"polygon.points_m must enclose an area, got {area:g} m^2")
        k = len(verts)
        for i in range(k):
            for j in range(i + 2, k):
                if i == 0 and j == k - 1:
                    continue
                a1, b1 = verts[i], verts[(i + 1) % k]
                a2, b2 = verts[j], verts[(j + 1) % k]
                if _segments_intersect(a1[None], b1[None], a2[None], b2[None]):
                    raise ParameterError(
                        f"polygon.points_m must not cross itself: edge {i} crosses edge {j}"
                    )

    @property
    def vertices(self) -> np.ndarray:
        """Vertices, shape (K, 2), m."""
        return np.array(self.points_m, dtype=float)

    def edges(self) -> tuple[np.ndarray, np.ndarray]:
        """Edge start and end points, each (K, 2), m."""
        a = self.vertices
        return a, np.roll(a, -1, axis=0)

    def ray(self, origins: Any, directions: Any) -> np.ndarray:
        """Distance (m) along each ray to the boundary, shape (R,); 0 from inside."""
        o, d = _as_rays(origins, directions)
        t = ray_segments(o, d, *self.edges())
        return np.where(_point_in_polygon(o, self.vertices), 0.0, t)

    def signed_distance(self, points: Any) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance (m, negative inside), shape (P,), and outward normals, (P, 2)."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        a, b = self.edges()
        dist, near = _segment_distance(p, a, b)
        k = np.argmin(dist, axis=1)
        idx = np.arange(len(p))
        d = dist[idx, k]
        nearest = near[idx, k]
        inside = _point_in_polygon(p, self.vertices)
        r = p - nearest
        rn = np.linalg.norm(r, axis=1)
        # Where the point sits on the boundary, use the edge normal pointing away from the
        # centroid.
        e = b[k] - a[k]
        en = np.stack([e[:, 1], -e[:, 0]], axis=1)
        en /= np.maximum(np.linalg.norm(en, axis=1), _EPS)[:, None]
        cen = self.vertices.mean(axis=0)
        en *= np.sign(np.einsum("pj,pj->p", en, nearest - cen) + _EPS)[:, None]
        normal = np.where(rn[:, None] > 1e-9, r / np.maximum(rn, _EPS)[:, None], en)
        normal = np.where(inside[:, None], -normal, normal)
        normal = np.where((rn[:, None] <= 1e-9), en, normal)
        return np.where(inside, -d, d), normal

    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max), m."""
        vtx = self.vertices
        return (*vtx.min(axis=0).tolist(), *vtx.max(axis=0).tolist())  # type: ignore[return-value]

    def to_dict(self) -> dict[str, Any]:
        """TOML form."""
        return {"kind": "polygon", "points_m": [list(p) for p in self.points_m]}


@dataclass(frozen=True)
class Box:
    """A rectangular obstacle, centre ``(x_m, y_m)``, sides ``length_m`` (along its own x)
    and ``width_m``, turned by ``angle_rad`` counter-clockwise."""

    x_m: float
    y_m: float
    length_m: float
    width_m: float
    angle_rad: float = 0.0
    kind: str = field(default="box", init=False, repr=False)

    def __post_init__(self) -> None:
        v.finite("box.x_m", self.x_m, "m")
        v.finite("box.y_m", self.y_m, "m")
        v.positive("box.length_m", self.length_m, "m")
        v.positive("box.width_m", self.width_m, "m")
        v.finite("box.angle_rad", self.angle_rad, "rad")

    @property
    def polygon(self) -> Polygon:
        """The box as a polygon (counter-clockwise)."""
        c, s = math.cos(self.angle_rad), math.sin(self.angle_rad)
        hl, hw = self.length_m / 2, self.width_m / 2
        local = [(-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw)]
        return Polygon(
            tuple((self.x_m + c * u - s * w, self.y_m + s * u + c * w) for u, w in local)
        )

    @property
    def vertices(self) -> np.ndarray:
        """Corners, shape (4, 2), m."""
        return self.polygon.vertices

    def ray(self, origins: Any, directions: Any) -> np.ndarray:
        """See :meth:`Polygon.ray`."""
        return self.polygon.ray(origins, directions)

    def signed_distance(self, points: Any) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Polygon.signed_distance`."""
        return self.polygon.signed_distance(points)

    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max), m."""
        return self.polygon.bounds()

    def to_dict(self) -> dict[str, Any]:
        """TOML form (angle in SI)."""
        return {
            "kind": "box",
            "x_m": self.x_m,
            "y_m": self.y_m,
            "length_m": self.length_m,
            "width_m": self.width_m,
            "angle_rad": self.angle_rad,
        }


Shape = Circle | Box | Polygon

#: Obstacle shapes by their TOML ``kind``.
SHAPES: dict[str, type] = {"circle": Circle, "box": Box, "polygon": Polygon}


@dataclass(frozen=True)
class Container:
    """The pool's walls: the rectangle ``[0, length_m] x [0, width_m]`` seen from inside."""

    length_m: float
    width_m: float

    def __post_init__(self) -> None:
        v.positive("pool.length_m", self.length_m, "m")
        v.positive("pool.width_m", self.width_m, "m")

    def ray(self, origins: Any, directions: Any) -> np.ndarray:
        """Distance (m) from each origin to the wall along its direction, shape (R,)."""
        o, d = _as_rays(origins, directions)
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.where(
                d[:, 0] > _EPS,
                (self.length_m - o[:, 0]) / d[:, 0],
                np.where(d[:, 0] < -_EPS, -o[:, 0] / d[:, 0], np.inf),
            )
            ty = np.where(
                d[:, 1] > _EPS,
                (self.width_m - o[:, 1]) / d[:, 1],
                np.where(d[:, 1] < -_EPS, -o[:, 1] / d[:, 1], np.inf),
            )
        return np.maximum(np.minimum(tx, ty), 0.0)

    def signed_distance(self, points: Any) -> tuple[np.ndarray, np.ndarray]:
        """Distance (m) from each point to the nearest wall, negative beyond it, shape (P,);
        and the normal pointing back into the water, (P, 2)."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        gaps = np.stack([p[:, 0], self.length_m - p[:, 0], p[:, 1], self.width_m - p[:, 1]], 1)
        normals = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
        k = np.argmin(gaps, axis=1)
        return gaps[np.arange(len(p)), k], normals[k]

    def contains(self, bounds: tuple[float, float, float, float], margin: float = 0.0) -> bool:
        """Whether a bounding box lies inside the walls (at least ``margin`` m from them)."""
        x0, y0, x1, y1 = bounds
        return (
            x0 >= margin
            and y0 >= margin
            and x1 <= self.length_m - margin
            and y1 <= self.width_m - margin
        )


def shapes_overlap(a: Shape, b: Shape) -> bool:
    """Whether two obstacles share any area (touching counts as overlapping)."""
    if isinstance(a, Circle) and isinstance(b, Circle):
        return bool(np.hypot(a.x_m - b.x_m, a.y_m - b.y_m) <= a.radius_m + b.radius_m)
    if isinstance(a, Circle):
        d, _ = b.signed_distance(a.centre[None, :])
        return bool(d[0] <= a.radius_m)
    if isinstance(b, Circle):
        d, _ = a.signed_distance(b.centre[None, :])
        return bool(d[0] <= b.radius_m)
    pa, pb = _as_polygon(a), _as_polygon(b)
    if _segments_intersect(*pa.edges(), *pb.edges()):
        return True
    return bool(
        _point_in_polygon(pa.vertices[:1], pb.vertices)[0]
        or _point_in_polygon(pb.vertices[:1], pa.vertices)[0]
    )


def _as_polygon(shape: Box | Polygon) -> Polygon:
    return shape.polygon if isinstance(shape, Box) else shape
