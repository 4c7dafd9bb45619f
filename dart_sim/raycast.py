"""Vectorised exact raycasts against the room's static pieces (upright boxes with a yaw).

Why: a DART raycast costs 3-10 us from Python per ray and per call, linear in the group's size,
so a 48-ray sonar reading costs about 0.3 ms; this slab test does all rays against all nearby
pieces in one numpy pass. It is exact for the shapes it handles (upright boxes on the floor,
which is all walls and boxes are); other robots (capsules, spheres) are still raycast by DART.
``tests/sim/test_sonar.py`` checks it against DART's detector and against an analytic formula.
"""

from __future__ import annotations

import math

import numpy as np

from dart_sim.rooms import Box

TINY = 1e-12


class BoxRaycaster:
    """All pieces of a scene; ``cast`` raycasts a fan of rays against a subset of them."""

    def __init__(self, pieces: list[Box]):
        self.cx = np.array([b.center[0] for b in pieces], dtype=float)
        self.cy = np.array([b.center[1] for b in pieces], dtype=float)
        self.c = np.array([math.cos(b.yaw) for b in pieces], dtype=float)
        self.s = np.array([math.sin(b.yaw) for b in pieces], dtype=float)
        self.hx = np.array([b.size[0] / 2.0 for b in pieces], dtype=float)
        self.hy = np.array([b.size[1] / 2.0 for b in pieces], dtype=float)
        self.h = np.array([b.height for b in pieces], dtype=float)
        self._cached_subset: np.ndarray | None = None
        self._cached: tuple[np.ndarray, ...] = ()

    def _params(self, subset: np.ndarray | None) -> tuple[np.ndarray, ...]:
        """Per-piece matrices for ``subset`` (cached: the subset changes rarely). With a ray row
        [ox, oy, 1] (origin) or [dx, dy] (direction), one matrix product gives every piece's local
        coordinates: u = c (x - cx) + s (y - cy), v = c (y - cy) - s (x - cx). The heights are
        one number when all pieces are alike (walls usually are): the vertical slab is then the
        same for every piece, computed once per ray. So is a ray's direction when no piece is
        turned (rooms from images): ``dir_uv`` is then None."""
        if self._cached_subset is not subset or not self._cached:
            idx = np.arange(len(self.cx)) if subset is None else np.asarray(subset, dtype=int)
            c, s, cx, cy = self.c[idx], self.s[idx], self.cx[idx], self.cy[idx]
            origin_uv = np.vstack([np.hstack([c, -s]), np.hstack([s, c]),
                                   np.hstack([-(c * cx + s * cy), s * cx - c * cy])])  # (3, 2B)
            dir_uv = None if (c == 1.0).all() and (s == 0.0).all() else origin_uv[:2]  # (2, 2B)
            half = np.vstack([self.hx[idx], self.hy[idx]])  # (2, B)
            height = self.h[idx]
            if len(height) and (height == height[0]).all():
                height = height[:1]
            self._cached = (idx, origin_uv, dir_uv, -half, half, height)
            self._cached_subset = subset
        return self._cached

    def cast(self, origins: np.ndarray, dirs: np.ndarray, length: float, subset: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For rays ``origins[k] + t dirs[k]`` (t in [0, length], dirs unit (R, 3)): the distance
        to the first piece hit (inf if none), the cosine of the angle between the ray and the
        face's normal there (0 if none) and the piece index (-1 if none). A ray starting inside a
        piece does not hit that piece. ``origins`` is (R, 3), or (G, 3) with G dividing R: each
        origin serves R / G consecutive rays (a sonar's rays share their transducer's origin, so
        the origin's share of the slab test is done once per transducer); (3,) serves all rays."""
        n_rays = len(dirs)
        idx, origin_uv, dir_uv, neg_half, half, height = self._params(subset)
        n = len(idx)
        if n == 0 or n_rays == 0:
            return np.full(n_rays, np.inf), np.zeros(n_rays), np.full(n_rays, -1)
        origins = origins.reshape(-1, 3)
        groups = len(origins)
        if n_rays % groups:
            raise ValueError(f"BoxRaycaster.cast: {groups} origins for {n_rays} rays")
        rows3 = np.empty((groups, 3))
        rows3[:, :2] = origins[:, :2]
        rows3[:, 2] = 1.0
        o_uv = (rows3 @ origin_uv).reshape(groups, 1, 2, n)  # u then v of the origin in every piece's frame
        # the same of the directions, (R, 2B) or, no piece turned, (R, 2); a ray parallel to a
        # face still gives finite numbers (with no piece turned, d @ [[1, -0], [0, 1]] + TINY is d + TINY)
        d_uv = (dirs[:, :2] @ dir_uv if dir_uv is not None else dirs[:, :2]) + TINY
        inv = (1.0 / d_uv).reshape(groups, -1, 2, n if dir_uv is not None else 1)  # (G, R / G, 2, B or 1)
        t1 = (neg_half - o_uv) * inv  # (G, R / G, 2, B)
        t2 = (half - o_uv) * inv
        near_uv = np.minimum(t1, t2)
        far_uv = np.maximum(t1, t2, out=t1)
        # the vertical slab [0, h]: the floor crossing is the same for every piece
        inv_z = (1.0 / (dirs[:, 2] + TINY)).reshape(groups, -1, 1)
        oz = origins[:, None, 2:3]  # (G, 1, 1)
        tz0 = -oz * inv_z  # (G, R / G, 1)
        tzh = (height - oz) * inv_z  # (G, R / G, B), or 1 for one height
        near_w = np.minimum(tz0, tzh)
        far_w = np.minimum(np.maximum(tz0, tzh), length)  # a hit beyond ``length`` is no hit
        near = np.maximum(near_uv[:, :, 0], near_uv[:, :, 1])  # (G, R / G, B)
        np.maximum(near, near_w, out=near)
        far = np.minimum(far_uv[:, :, 0], far_uv[:, :, 1])
        np.minimum(far, far_w, out=far)
        missed = near > far
        missed |= near < 0.0
        near[missed] = np.inf
        near = near.reshape(n_rays, n)
        best = near.argmin(axis=1)
        dist = near.min(axis=1)  # near[k, best[k]]
        cosine = np.zeros(n_rays)
        piece = np.full(n_rays, -1)
        got = (dist < np.inf).nonzero()[0]
        if len(got) == 0:
            return dist, cosine, piece
        b = best[got]
        piece[got] = idx[b]
        # the face entered is that of the slab entered last; its normal is that slab's axis, so
        # the cosine of incidence is the ray's component along that axis
        entered = near_uv.reshape(n_rays, 2, n)
        nu, nv = entered[got, 0, b], entered[got, 1, b]
        nw = near_w.reshape(n_rays, -1)
        nw = nw[got, 0] if nw.shape[1] == 1 else nw[got, b]
        along = d_uv.reshape(n_rays, 2, -1)
        at = b if along.shape[2] > 1 else 0
        cosine[got] = np.where((nu >= nv) & (nu >= nw), np.abs(along[got, 0, at]),
                               np.where(nv >= nw, np.abs(along[got, 1, at]), np.abs(dirs[got, 2])))
        return dist, cosine, piece


def dart_cast(group, origins: np.ndarray, dirs: np.ndarray, length: float, mask: np.ndarray | None = None,
              option=None, result=None, shape_ids: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The same triple as ``BoxRaycaster.cast`` from DART raycasts on ``group`` (only the rays
    where ``mask`` is true); the third array holds the hit shape's id (-1 if ``shape_ids`` is
    false: the caller knows who was hit)."""
    dirs = np.asarray(dirs, dtype=float)
    n_rays = len(dirs)
    dist = np.full(n_rays, np.inf)
    cosine = np.zeros(n_rays)
    owner = np.full(n_rays, -1)
    origins = np.broadcast_to(np.asarray(origins, dtype=float), (n_rays, 3))
    rows = np.arange(n_rays) if mask is None else np.flatnonzero(mask)
    starts = np.ascontiguousarray(origins[rows])
    ends = starts + dirs[rows] * length
    for j, k in enumerate(rows.tolist()):
        result.clear()
        if group.raycast(starts[j], ends[j], option, result):
            hit = result.mRayHits[0]
            dist[k] = hit.mFraction * length
            nx, ny, nz = hit.mNormal.tolist()
            cosine[k] = -(dirs[k, 0] * nx + dirs[k, 1] * ny + dirs[k, 2] * nz)
            if shape_ids:
                owner[k] = hit.mCollisionObject.getShape().getID()
    return dist, cosine, owner
