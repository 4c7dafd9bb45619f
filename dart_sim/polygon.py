"""Plain 2-D polygon geometry used by the room loaders, the validator and the rasteriser.

Polygons are ``(N, 2)`` float arrays, the last vertex not repeated, either orientation.
"""

from __future__ import annotations

import math

import numpy as np


def signed_area(poly: np.ndarray) -> float:
    """The shoelace area: positive for a counter-clockwise polygon."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def ccw(poly: np.ndarray) -> np.ndarray:
    """The same polygon in counter-clockwise order."""
    return poly if signed_area(poly) >= 0 else poly[::-1].copy()


def _segments_cross(p1, p2, q1, q2) -> bool:
    """True when closed segments p1p2 and q1q2 share a point."""

    def orient(a, b, c) -> float:
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    def on_seg(a, b, c) -> bool:
        return min(a[0], b[0]) - 1e-12 <= c[0] <= max(a[0], b[0]) + 1e-12 and (
            min(a[1], b[1]) - 1e-12 <= c[1] <= max(a[1], b[1]) + 1e-12
        )

    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return True
    eps = 1e-12
    return (
        (abs(d1) <= eps and on_seg(q1, q2, p1))
        or (abs(d2) <= eps and on_seg(q1, q2, p2))
        or (abs(d3) <= eps and on_seg(p1, p2, q1))
        or (abs(d4) <= eps and on_seg(p1, p2, q2))
    )


def self_intersection(poly: np.ndarray) -> tuple[int, int] | None:
    """The indices of two non-adjacent edges that touch or cross, or None for a simple polygon.

    Edge i runs from vertex i to vertex i+1. A bounding-box sweep keeps it near O(n log n) for the
    few-hundred-vertex outlines rooms have.
    """
    n = len(poly)
    a = poly
    b = np.roll(poly, -1, axis=0)
    xmin = np.minimum(a[:, 0], b[:, 0])
    xmax = np.maximum(a[:, 0], b[:, 0])
    ymin = np.minimum(a[:, 1], b[:, 1])
    ymax = np.maximum(a[:, 1], b[:, 1])
    order = np.argsort(xmin)
    active: list[int] = []
    for i in order:
        active = [k for k in active if xmax[k] >= xmin[i] - 1e-12]
        for k in active:
            if abs(i - k) in (1, n - 1):
                continue  # neighbours share a vertex by construction
            if ymax[k] < ymin[i] - 1e-12 or ymax[i] < ymin[k] - 1e-12:
                continue
            if _segments_cross(a[i], b[i], a[k], b[k]):
                return (min(i, k), max(i, k))
        active.append(int(i))
    return None


def remove_collinear(poly: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """The polygon without repeated vertices and without vertices on a straight line."""
    pts = [p for i, p in enumerate(poly) if np.linalg.norm(p - poly[i - 1]) > tol]
    changed = True
    while changed and len(pts) > 3:
        changed = False
        out = []
        m = len(pts)
        for i in range(m):
            a, p, c = pts[i - 1], pts[i], pts[(i + 1) % m]
            cross = (p[0] - a[0]) * (c[1] - a[1]) - (p[1] - a[1]) * (c[0] - a[0])
            if abs(cross) <= tol * max(1.0, np.linalg.norm(c - a)):
                changed = True
                continue
            out.append(p)
        pts = out if len(out) >= 3 else pts
        if len(out) < 3:
            break
    return np.array(pts, dtype=float)


def _dp_open(points: np.ndarray, tol: float) -> list[int]:
    """Douglas-Peucker on an open polyline: the indices kept (first and last always)."""
    keep = [0, len(points) - 1]
    stack = [(0, len(points) - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        a, b = points[i], points[j]
        seg = b - a
        length = math.hypot(seg[0], seg[1])
        mid = points[i + 1 : j]
        if length < 1e-12:
            d = np.hypot(mid[:, 0] - a[0], mid[:, 1] - a[1])
        else:
            d = np.abs(seg[0] * (mid[:, 1] - a[1]) - seg[1] * (mid[:, 0] - a[0])) / length
        k = int(np.argmax(d))
        if d[k] > tol:
            keep.append(i + 1 + k)
            stack.append((i, i + 1 + k))
            stack.append((i + 1 + k, j))
    return sorted(keep)


def simplify(poly: np.ndarray, tol: float) -> np.ndarray:
    """Douglas-Peucker simplification of a closed polygon that stays simple.

    Returns the simplified polygon, or the input (minus collinear points) when simplifying at
    ``tol`` would make it self-intersecting or degenerate; the tolerance is halved until it works.
    """
    base = remove_collinear(poly)
    while tol > 1e-4:
        n = len(base)
        # split the ring at the two mutually farthest-apart vertices so both halves are open chains
        i0 = 0
        i1 = int(np.argmax(np.hypot(*(base - base[i0]).T)))
        ring = np.vstack([base, base[:1]])
        first = ring[i0 : i1 + 1]
        second = np.vstack([base[i1:], base[:1]])
        k1 = _dp_open(first, tol)
        k2 = _dp_open(second, tol)
        idx = [i0 + k for k in k1] + [(i1 + k) % n for k in k2[1:-1]]
        out = remove_collinear(base[idx])
        if len(out) >= 3 and self_intersection(out) is None and abs(signed_area(out)) > 1e-9:
            return out
        tol /= 2.0
    return base


def point_in_polygon(px: np.ndarray, py: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd test, vectorised over the points; boundary points may go either way."""
    inside = np.zeros(np.broadcast(px, py).shape, dtype=bool)
    x0, y0 = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    for a, b, c, d in zip(x0, y0, x1, y1, strict=True):
        if b == d:
            continue
        cond = (b > py) != (d > py)
        xint = a + (py - b) * (c - a) / (d - b)
        inside ^= cond & (px < xint)
    return inside


def segment_distance(px: float, py: float, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances from point (px, py) to every segment a[k]-b[k] (arrays of shape (M, 2))."""
    ab = b - a
    ap = np.array([px, py]) - a
    denom = np.maximum((ab * ab).sum(axis=1), 1e-18)
    t = np.clip((ap * ab).sum(axis=1) / denom, 0.0, 1.0)
    closest = a + ab * t[:, None]
    return np.hypot(closest[:, 0] - px, closest[:, 1] - py)
