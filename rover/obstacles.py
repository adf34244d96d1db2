"""Keep-out regions in the world plane: circles and convex polygons (metres).

A circle is ``(x, y, radius)``; a convex polygon is a sequence of 3 to ``MAX_VERTICES``
vertices ``((x, y), ...)`` in either order. :func:`obstacle` checks and normalises one
(polygons counter-clockwise); :func:`clearance` is the exact signed distance of points from
its boundary (negative inside), the measure of the driven paths; :func:`half_planes` is the
planner's description of a region (docs/planner.md, "Keep-out regions").
"""

from __future__ import annotations

import math

import numpy as np

MAX_VERTICES = 8  # vertices of a keep-out polygon, at most
MAX_EXTENT = 100.0  # radius of a circle, and of a polygon's bounding circle, at most [m]


def is_circle(o) -> bool:
    """True for a normalised circle ``(x, y, radius)``, False for a polygon."""
    return not isinstance(o[0], tuple)


def obstacle(value, name: str = "obstacle") -> tuple:
    """``value`` as a circle ``(x, y, radius)`` of floats or a convex polygon of
    counter-clockwise ``(x, y)`` float pairs; a ValueError naming ``name`` otherwise."""
    try:
        items = list(value)
        if len(items) == 3 and all(np.ndim(v) == 0 for v in items):
            x, y, r = (float(v) for v in items)
            if math.isfinite(x) and math.isfinite(y) and 0.0 < r <= MAX_EXTENT:
                return x, y, r
            raise ValueError
        pts = np.array(items, dtype=float)
    except (TypeError, ValueError):
        pts = None
    if pts is None or pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
        raise ValueError(f"{name} must be a circle (x [m], y [m], radius in (0, "
                         f"{MAX_EXTENT:g}] m) or a convex polygon of 3 to {MAX_VERTICES} "
                         f"(x, y) vertices [m], got {value!r}")
    if not 3 <= len(pts) <= MAX_VERTICES:
        raise ValueError(f"{name} must have 3 to {MAX_VERTICES} vertices, got {len(pts)}")
    edges = np.roll(pts, -1, axis=0) - pts
    turns = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] \
        - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    if turns.sum() < 0.0:  # clockwise: reverse
        pts, turns = pts[::-1], -turns[::-1]
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    if np.any(turns <= 1e-9 * lengths.max() ** 2) or lengths.max() == 0.0:
        raise ValueError(f"{name} must be a convex polygon, its vertices in order with no "
                         f"three on a line, got {value!r}")
    if np.hypot(*(pts - pts.mean(axis=0)).T).max() > MAX_EXTENT:
        raise ValueError(f"{name} must fit in a circle of radius {MAX_EXTENT:g} m, got "
                         f"{value!r}")
    return tuple((float(x), float(y)) for x, y in pts)


def obstacles(values, name: str = "obstacles") -> tuple:
    """A sequence of keep-out regions, each checked by :func:`obstacle`."""
    return tuple(obstacle(o, f"{name}[{i}]") for i, o in enumerate(values))


def bounding_circle(o) -> tuple[float, float, float]:
    """A circle (x, y, radius) [m] that holds the region: the circle itself, or the
    circle about a polygon's vertex centroid through its farthest vertex."""
    if is_circle(o):
        return o
    pts = np.asarray(o)
    c = pts.mean(axis=0)
    return float(c[0]), float(c[1]), float(np.hypot(*(pts - c).T).max())


def half_planes(o) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals n (M, 2) and offsets b (M,) with the polygon = {p : n . p <= b}:
    one per edge, then one per vertex along its outward bisector (a supporting line
    through the vertex). The largest n . p - b is then within (1/cos(theta/4) - 1) of the
    distance outside the polygon (theta a vertex's exterior angle; 8 % for a square)
    where the edges alone would give (1/cos(theta/2) - 1) (41 %)."""
    pts = np.asarray(o, dtype=float)
    edges = np.roll(pts, -1, axis=0) - pts
    n_edge = np.stack([edges[:, 1], -edges[:, 0]], axis=1)  # outward for counter-clockwise
    n_edge /= np.linalg.norm(n_edge, axis=1)[:, None]
    n_vertex = n_edge + np.roll(n_edge, 1, axis=0)  # vertex i: edges i-1 and i
    n_vertex /= np.linalg.norm(n_vertex, axis=1)[:, None]
    normals = np.vstack([n_edge, n_vertex])
    offsets = np.concatenate([np.sum(n_edge * pts, axis=1), np.sum(n_vertex * pts, axis=1)])
    return normals, offsets


def clearance(x, y, o) -> np.ndarray:
    """Signed distance [m] of the points (x, y) from the region's boundary: positive
    outside, negative inside."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if is_circle(o):
        return np.hypot(x - o[0], y - o[1]) - o[2]
    pts = np.asarray(o)
    p = np.stack([x, y], axis=-1)[..., None, :]  # (..., 1, 2)
    a, ab = pts, np.roll(pts, -1, axis=0) - pts
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.sum(ab * ab, axis=-1), 0.0, 1.0)
    outside = np.linalg.norm(p - a - t[..., None] * ab, axis=-1).min(axis=-1)
    normals, offsets = half_planes(o)
    m = len(pts)
    depth = (np.sum(p[..., 0, :][..., None, :] * normals[:m], axis=-1) - offsets[:m]).max(-1)
    return np.where(depth > 0.0, outside, depth)
