"""Exact ray intersections with posed robot bodies (boxes, spheres, capsules), batched in numpy.

A ``Bodies`` holds the shapes of M robots (as ``BodyShapes.pose`` places them) as the columns of
one 4-row matrix per robot, so that a batch of rays, each tested against every shape of one robot,
takes all its dot products (ray origin and direction against every box axis, shape centre and
shape axis, offsets included) in one matrix product; the rest is elementwise, a few dozen numpy
calls for the whole batch, on arrays laid out shape by ray (numpy's cost here is per call, and
contiguous blocks are the cheap ones). Spheres and capsules share one quadric test: a capsule is
the side of a finite cylinder plus two spheres (its caps, which cover the cylinder's end discs),
a sphere is a cylinder of no axis. Positions are relative to each robot's base, so the products
stay accurate far from the room's origin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TINY = 1e-12


@dataclass(frozen=True)
class ShapeSizes:
    """The fixed sizes of one robot's shapes, in column order: the boxes' half sizes along their
    x, y and z axes, negated and as they are (2, 3, B, 1); per quadric (the spheres, then the
    capsules' caps, then the capsules' sides) radius and half length along its axis (0 for a
    sphere) (Q, 1)."""

    box_half: np.ndarray
    radius: np.ndarray
    half_length: np.ndarray

    @property
    def n_boxes(self) -> int:
        """How many boxes."""
        return self.box_half.shape[2]


def _slab_hits(uo: np.ndarray, ud: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rays against n boxes: ``uo``, ``ud`` (3, n, P) are the coordinates of each ray's origin
    (relative to the box's centre) and direction along the boxes' x, y and z axes, ``half`` the
    half sizes, negated and as they are (2, 3, n, 1). Returns the distance to each box ((n, P);
    inf where missed or starting inside) and the cosine of incidence there (the direction's
    component along the axis of the slab entered last, whose face the ray enters)."""
    ud = ud + TINY  # a ray parallel to a face still gives finite numbers
    inv = 1.0 / ud
    t1 = (half[0] - uo) * inv
    t2 = (half[1] - uo) * inv
    near3 = np.minimum(t1, t2)
    near, far = np.maximum.reduce(near3), np.minimum.reduce(np.maximum(t1, t2))
    nx, ny, nz = near3
    a = np.abs(ud)
    cosine = np.where((nx >= ny) & (nx >= nz), a[0], np.where(ny >= nz, a[1], a[2]))
    return np.where((near <= far) & (near >= 0.0), near, np.inf), cosine


def _quadric_hits(oc: np.ndarray, dc: np.ndarray, oa: np.ndarray, da: np.ndarray, od: np.ndarray,
                  oo: np.ndarray, sizes: ShapeSizes) -> tuple[np.ndarray, np.ndarray]:
    """Rays against spheres and finite cylinder sides (Q of them), from (Q, P) ``oc`` = o.c -
    (c.c - r^2) / 2 (o the ray's origin, d its direction, c the shape's centre, r its radius),
    ``dc`` = d.c, ``oa`` = (o - c).a and ``da`` = d.a (a the unit axis; 0 for spheres), and
    (P,) ``od`` = o.d, ``oo`` = o.o. The entry point solves |(o + t d - c) across a| = r and
    must lie within the half length. Returns the distance ((Q, P); inf where missed) and the
    cosine of incidence (d.normal = -root / r at the entry point; not a number where missed)."""
    na = da * da - 1.0  # -|d across a|^2 (d is a unit vector); 0 for a ray along a capsule's axis
    b = od - dc - oa * da  # (o - c) across a . d across a
    c = oo - 2.0 * oc - oa * oa  # |(o - c) across a|^2 - r^2
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.sqrt(b * b + na * c)  # not a number where the ray misses: no comparison holds there
        t = (b + root) / na
        hit = (t >= 0.0) & (np.abs(oa + t * da) <= sizes.half_length)
    return np.where(hit, t, np.inf), root / sizes.radius


@dataclass(frozen=True)
class Bodies:
    """The shapes of M posed robots. ``base`` (M, 3): each robot's reference point; ``columns``
    (M, 4, 3B + 2Q): a vector and an offset per column, so that [o, 1] . column gives what the
    tests need of a ray's origin o (relative to ``base``) and [d, 0] . column of its direction d:
    the box axes ([all x, all y, all z]; offset -centre . axis), the quadrics' centres (offset
    -(c.c - r^2) / 2) and unit axes (0 for spheres; offset -centre . axis)."""

    base: np.ndarray
    columns: np.ndarray
    sizes: ShapeSizes

    def cast(self, origins: np.ndarray, dirs: np.ndarray, robot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ray k (``origins[k] + t dirs[k]``, t >= 0, unit ``dirs``; both (P, 3)) against every
        shape of robot ``robot[k]``: the distance to the nearest shape hit (inf if none; a ray
        starting inside a shape does not hit it) and the cosine of the angle of incidence there
        (meaningless where none), each (P,)."""
        n = len(dirs)
        rays = np.zeros((n, 2, 4))
        rays[:, 0, :3] = origins - self.base[robot]
        rays[:, 0, 3] = 1.0
        rays[:, 1, :3] = dirs
        prod = np.ascontiguousarray((rays @ self.columns[robot]).transpose(1, 2, 0))  # (2, columns, P)
        own = (rays[:, :, :3] @ rays[:, 0, :3, None])[:, :, 0]  # (P, 2): o.o and d.o
        oo, od = own[:, 0], own[:, 1]
        nb = self.sizes.n_boxes
        nq = (prod.shape[1] - 3 * nb) // 2
        boxes = _slab_hits(prod[0, :3 * nb].reshape(3, nb, n), prod[1, :3 * nb].reshape(3, nb, n), self.sizes.box_half)
        quadrics = _quadric_hits(prod[0, 3 * nb:3 * nb + nq], prod[1, 3 * nb:3 * nb + nq], prod[0, 3 * nb + nq:],
                                 prod[1, 3 * nb + nq:], od, oo, self.sizes)
        dist = np.concatenate([boxes[0], quadrics[0]])
        nearest = dist.argmin(axis=0)
        rows = np.arange(n)
        return dist[nearest, rows], np.concatenate([boxes[1], quadrics[1]])[nearest, rows]
