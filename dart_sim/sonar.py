"""The NAO's two chest sonars, simulated by raycasts (walls and boxes by the exact vectorised
slab test of ``raycast.py`` or by DART's detector; other robots by the exact batched test of
``body_rays.py`` on their DART shapes, posed as DART poses them, or by DART's detector).

Each transducer is a cone (60 degrees) sampled by rays in three elevation rows (horizontal, and
tilted up and down so low boxes are seen); the floor and the robot's own body are not in the
raycast groups. A ray's hit is an echo candidate unless it meets the surface at grazing incidence
(ultrasound reflects away, no echo comes back). Each reflector (a wall piece, a box, another
robot) returns one echo, from its nearest accepted hit; echoes closer together than ``echo_gap``
merge; noise, 1 cm quantisation and the profile's range limits apply; at most 10 echoes, nearest
first. Below the minimum range the sonar reports presence only. Optionally (rates 0 by default)
each echo goes missing with probability ``missing_rate`` and each transducer's reading gains,
with probability ``spurious_rate``, a spurious echo uniform within the profile's range.

Profiles (``source``, ``v5``, ``v6``) and the transducers' mounting live in
``bt_nao.bodies.nao_spec``, shared with the real NAO's body; they are re-exported here.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import dartpy as dart
import numpy as np

from bt_nao.bodies.base import SonarReading, SonarSpec
from bt_nao.bodies.nao_spec import (  # noqa: F401  (re-exported: the simulator's users import them from here)
    PROFILES,
    SONAR_X,
    SONAR_Y,
    SONAR_YAW,
    SONAR_Z,
    SonarProfile,
    sonar_specs,
)
from bt_nao.geometry import Pose2D
from dart_sim.body_rays import Bodies
from dart_sim.raycast import BoxRaycaster, dart_cast

MAX_ECHOES = 10
STATIC_OWNER_BASE = 1000  # reflector ids of static pieces in the numpy path: -(1000 + index)
QUANTUM = 0.01  # the sonar's resolution (m)
QUANTA_PER_M = round(1 / QUANTUM)  # 100: k / 100 is the float nearest k cm, as round(k * QUANTUM, 2) is (for every k)
ROBOT_RADIUS = 0.22  # every shape of a NAO lies within this distance of its base axis (m)


@functools.lru_cache(maxsize=8)
def _static_owners(n_pieces: int) -> np.ndarray:
    """The reflector id of each of ``n_pieces`` static pieces, -(STATIC_OWNER_BASE + index), and
    0 last: indexed by the raycaster's piece (-1 for none), one gather gives every ray's."""
    return np.append(-(STATIC_OWNER_BASE + np.arange(n_pieces)), 0)


def cone_directions(yaw: float, cone: float, n_rays: int) -> np.ndarray:
    """Unit ray directions (n, 3) in the base frame filling a cone of full angle ``cone``.

    Half the rays lie in the horizontal plane across the whole cone, a quarter each in rows
    tilted up and down by a third of the cone's half angle.
    """
    half = cone / 2.0
    n_mid = max(n_rays - 2 * (n_rays // 4), 1)
    rows = [(0.0, n_mid), (-half / 3.0, n_rays // 4), (half / 3.0, n_rays // 4)]
    dirs = []
    for elev, count in rows:
        if count <= 0:
            continue
        width = math.sqrt(max(half * half - elev * elev, 0.0))  # the cone's half width at this elevation
        azs = np.linspace(-width, width, count) if count > 1 else np.array([0.0])
        for az in azs:
            a = yaw + az
            dirs.append((math.cos(elev) * math.cos(a), math.cos(elev) * math.sin(a), math.sin(elev)))
    return np.array(dirs)


def _rays_entering(origins: np.ndarray, dirs: np.ndarray, limit: np.ndarray, xy: np.ndarray, r: float) -> np.ndarray:
    """Which rays (columns) enter the vertical cylinders of radius ``r`` around the points ``xy``
    (M, 2) (rows) before ``limit`` (per ray): only those can hit a robot standing there before
    they hit anything else. Laid out (M, R), the rays along the fast axis: numpy's cost is per
    call and per inner loop, and the loops are then R long, not M."""
    ox, oy = origins[:, 0] - xy[:, 0:1], origins[:, 1] - xy[:, 1:2]  # (M, R)
    hx, hy = dirs[:, 0], dirs[:, 1]
    a = np.maximum(hx * hx + hy * hy, 1e-12)
    b = ox * hx + oy * hy
    with np.errstate(invalid="ignore"):  # not a number where the line misses the circle: no comparison holds
        root = np.sqrt(b * b - a * (ox * ox + oy * oy - r * r))
        return (root >= b) & (-b - root <= limit * a)  # leaves it ahead, enters it before the limit


Hits = tuple[np.ndarray, np.ndarray, np.ndarray]  # per ray: distance (inf: none), cosine of incidence, reflector


@dataclass(frozen=True)
class Other:
    """Another robot as a sonar sees it through DART: where it stands, its body shapes (a DART
    collision group) and the reflector id its echo carries."""

    pose: Pose2D
    group: object
    reflector: int


@dataclass(frozen=True)
class NumpyRobots:
    """Other robots for the batched raycast: where they stand (M poses), the reflector id each
    one's echo carries (M,), ``bodies()``: the ``Bodies`` of all M (called only when some ray may
    reach one), and ``allowed`` (M, R): which rays may see each robot (None: all; a robot's own
    rays never see itself)."""

    poses: tuple[Pose2D, ...]
    reflectors: np.ndarray
    bodies: Callable[[], Bodies]
    allowed: np.ndarray | None = None


def _nearest_per_ray(rays: np.ndarray, robots: np.ndarray, dist: np.ndarray) -> np.ndarray | None:
    """Indices into ``rays``/``robots``/``dist`` (one entry per ray-robot pair, sorted by robot)
    of each ray's nearest pair (ties: the pair of the first robot); None when no ray has two
    pairs (the usual case)."""
    if len(rays) < 2 or robots[0] == robots[-1]:  # one robot: its pairs are distinct rays
        return None
    order = np.lexsort((dist, rays))  # by ray, then distance; stable
    ranked = rays[order]
    first = np.empty(len(ranked), dtype=bool)
    first[0] = True
    np.not_equal(ranked[1:], ranked[:-1], out=first[1:])
    return None if first.all() else order[first]


def numpy_robot_hits(origins: np.ndarray, dirs: np.ndarray, length: float, hits: Hits, robots: NumpyRobots) -> Hits:
    """``hits`` (against walls and boxes; updated in place) with the other robots added where one
    is nearer: only the rays that enter a robot's ``ROBOT_RADIUS`` cylinder before their hit are
    tested, all in one batch against every shape of that robot."""
    dist, cosine, owner = hits
    limit = np.minimum(dist, length)
    enter = _rays_entering(origins, dirs, limit, np.array([[p.x, p.y] for p in robots.poses]).reshape(-1, 2),
                           ROBOT_RADIUS)
    if robots.allowed is not None:
        enter &= robots.allowed
    who, rays = enter.nonzero()  # by robot, then ray
    if len(rays) == 0:
        return hits
    d2, c2 = robots.bodies().cast(origins[rays], dirs[rays], who)
    best = _nearest_per_ray(rays, who, d2)
    if best is not None:
        rays, d2, c2, who = rays[best], d2[best], c2[best], who[best]
    closer = d2 < limit[rays]
    rays = rays[closer]
    dist[rays], cosine[rays], owner[rays] = d2[closer], c2[closer], robots.reflectors[who[closer]]
    return hits


def split_hits(hits: Hits, ok: np.ndarray, bounds: list[int]) -> list[list[tuple[float, int]]]:
    """Per span of rays [bounds[i], bounds[i + 1]), the (distance, reflector) of its rays where
    ``ok``, in ray order."""
    sel = ok.nonzero()[0]
    dist, owner = hits[0][sel].tolist(), hits[2][sel].tolist()
    cut = sel.searchsorted(bounds).tolist()
    return [list(zip(dist[a:b], owner[a:b], strict=True)) for a, b in zip(cut[:-1], cut[1:], strict=True)]


@dataclass(frozen=True)
class NumpyStatic:
    """Static pieces for the vectorised raycaster: all of them and the indices near the robot."""

    raycaster: BoxRaycaster
    subset: np.ndarray


class SonarArray:
    """The two sonars of one robot: ``raw`` raycasts the scene (or ``fan`` + ``static_hits`` +
    ``robot_hits`` + ``finish`` when the world batches several robots) and ``reading`` turns the
    hits into a SonarReading."""

    def __init__(
        self,
        specs: tuple[SonarSpec, ...],
        n_rays: int = 24,
        max_incidence: float = math.radians(75.0),
        sigma: float = 0.01,
        echo_gap: float = 0.05,
        spurious_rate: float = 0.0,
        missing_rate: float = 0.0,
    ):
        self.specs = specs
        self.n_rays = n_rays
        self.cos_max_incidence = math.cos(max_incidence)
        self.sigma = sigma
        self.echo_gap = echo_gap
        self.spurious_rate = spurious_rate  # per transducer and reading: one echo from nowhere
        self.missing_rate = missing_rate  # per echo: dropped
        self.dirs = [cone_directions(s.yaw, s.cone, n_rays) for s in specs]
        self._all_dirs = np.vstack(self.dirs)
        self._mounts = np.array([[s.x, s.y, s.z] for s in specs])
        self._counts = np.array([len(d) for d in self.dirs])
        self._bounds = np.concatenate([[0], np.cumsum(self._counts)]).tolist()
        self._ray_mounts = np.repeat(self._mounts, self._counts, axis=0)  # each ray's transducer
        self._option = dart.collision.RaycastOption()
        self._result = dart.collision.RaycastResult()
        self._cache_key: tuple | None = None
        self._cache_raw: list[list[tuple[float, int]]] | None = None

    @property
    def length(self) -> float:
        """How far the rays reach (m): a little beyond the longest range."""
        return max(s.max_range for s in self.specs) + 0.05

    def cache_key(self, pose: Pose2D, other_poses: Sequence[Pose2D]) -> tuple:
        """What the raw hits depend on: this robot's pose and the other robots' in view."""
        return (pose, tuple(other_poses))  # Pose2D is a tuple

    def cached(self, key: tuple) -> list[list[tuple[float, int]]] | None:
        """The raw hits computed for ``key`` last time, or None (nothing moved: same hits)."""
        return self._cache_raw if key == self._cache_key else None

    def fan(self, pose: Pose2D) -> tuple[np.ndarray, np.ndarray]:
        """Origins and unit directions (R, 3) of every ray of every transducer at ``pose``."""
        return self.fans([pose])

    def fans(self, poses: Sequence[Pose2D]) -> tuple[np.ndarray, np.ndarray]:
        """``fan`` of several robots with this array's geometry, stacked (robot by robot)."""
        turns: list[float] = []  # rotations, transposed, flat (numpy builds an array from a flat list faster)
        shifts: list[float] = []
        for p in poses:
            c, s = math.cos(p.theta), math.sin(p.theta)
            turns += (c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0)
            shifts += (p.x, p.y, 0.0)
        turn = np.array(turns).reshape(-1, 3, 3)
        origins = self._ray_mounts @ turn + np.array(shifts).reshape(-1, 1, 3)
        return origins.reshape(-1, 3), (self._all_dirs @ turn).reshape(-1, 3)

    def robot_hits(self, origins: np.ndarray, dirs: np.ndarray, hits: Hits, others: list[Other] | NumpyRobots) -> Hits:
        """``hits`` with the other robots added where one is nearer (``hits`` may be updated in
        place): ``others`` is a ``NumpyRobots`` (one batched test) or a list of ``Other`` (DART
        raycasts, ray by ray)."""
        if isinstance(others, NumpyRobots):
            return numpy_robot_hits(origins, dirs, self.length, hits, others)
        return self._dart_robot_hits(origins, dirs, hits, others) if others else hits

    def _dart_robot_hits(self, origins: np.ndarray, dirs: np.ndarray, hits: Hits, others: list[Other]) -> Hits:
        """``hits`` with ``others`` added by DART raycasts, only for the rays that enter a robot's
        ``ROBOT_RADIUS`` cylinder before their hit."""
        dist, cosine, owner = hits
        xy = np.array([[o.pose.x, o.pose.y] for o in others])
        masks = _rays_entering(origins, dirs, np.minimum(dist, self.length), xy, ROBOT_RADIUS)
        for m, other in enumerate(others):
            if not masks[m].any():
                continue
            d2, c2, _ = dart_cast(other.group, origins, dirs, self.length, masks[m], self._option, self._result, False)
            closer = d2 < dist
            if closer.any():
                dist = np.where(closer, d2, dist)
                cosine = np.where(closer, c2, cosine)
                owner = np.where(closer, other.reflector, owner)
        return dist, cosine, owner

    def finish(self, key: tuple, hits: Hits) -> list[list[tuple[float, int]]]:
        """Reject grazing hits and split per transducer: the raw hits, remembered for ``key``."""
        raw = split_hits(hits, self.accept(hits[0], hits[1]), self._bounds)
        self.remember(key, raw)
        return raw

    def remember(self, key: tuple, raw: list[list[tuple[float, int]]]) -> None:
        """Keep ``raw`` as the hits for ``key`` (see ``cached``)."""
        self._cache_key, self._cache_raw = key, raw

    def bounds(self, n_robots: int) -> list[int]:
        """Where each transducer's rays start in ``fans`` of ``n_robots`` robots, and the end."""
        per = self._bounds[-1]
        return [k * per + b for k in range(n_robots) for b in self._bounds[:-1]] + [n_robots * per]

    def shared_origins(self, origins: np.ndarray) -> np.ndarray:
        """``origins`` of ``fans`` (R, 3) as one row per transducer (its rays all start there),
        for the raycaster to do each origin's share of the work once; as they are when the
        transducers' ray counts differ."""
        per = self._bounds[1]
        if len(origins) % per or any(count != per for count in self._counts.tolist()):
            return origins
        return origins[::per]

    def accept(self, dist: np.ndarray, cosine: np.ndarray) -> np.ndarray:
        """Which hits send an echo back: all but those at grazing incidence (which still shadow
        whatever lies behind them); ``cosine`` is that of the angle of incidence."""
        return np.isfinite(dist) & (cosine >= self.cos_max_incidence)

    def static_hits(self, static, origins: np.ndarray, dirs: np.ndarray) -> Hits:
        """(distance, cosine of incidence, reflector) of every ray against the walls and boxes:
        ``static`` is a ``NumpyStatic`` or a DART collision group."""
        if isinstance(static, NumpyStatic):
            dist, cosine, piece = static.raycaster.cast(self.shared_origins(origins), dirs, self.length, static.subset)
            return dist, cosine, _static_owners(len(static.raycaster.cx))[piece]
        return dart_cast(static, origins, dirs, self.length, None, self._option, self._result)  # shape ids

    def raw(self, pose: Pose2D, static, others: list[Other] | NumpyRobots) -> list[list[tuple[float, int]]]:
        """Per transducer, the accepted (distance, reflector) of its rays from ``pose``; ``others``
        are the other robots near enough to be seen (see ``robot_hits``). Cached while nothing
        moved."""
        key = self.cache_key(pose, others.poses if isinstance(others, NumpyRobots) else [o.pose for o in others])
        hit = self.cached(key)
        if hit is not None:
            return hit
        origins, dirs = self.fan(pose)
        hits = self.static_hits(static, origins, dirs)
        return self.finish(key, self.robot_hits(origins, dirs, hits, others))

    def reading(self, raw: list[list[tuple[float, int]]], stamp: float, rng: np.random.Generator | None) -> SonarReading:
        """Turn raw hits into echoes (noise from ``rng``; exact when ``rng`` is None)."""
        echoes: dict[str, tuple[float, ...]] = {}
        presence: dict[str, bool] = {}
        for spec, hits in zip(self.specs, raw, strict=True):
            clusters = self._clusters(hits)
            if rng is not None and self.sigma > 0 and clusters:
                noise = rng.normal(0.0, self.sigma, len(clusters)).tolist()
                clusters = [d + e for d, e in zip(clusters, noise, strict=True)]
            # drawn only at a positive rate: with both rates 0 the robot's stream is as it was
            if rng is not None and self.missing_rate > 0 and clusters:
                kept = rng.random(len(clusters)) >= self.missing_rate
                clusters = [d for d, k in zip(clusters, kept.tolist(), strict=True) if k]
            if rng is not None and self.spurious_rate > 0 and rng.random() < self.spurious_rate:
                clusters.append(float(rng.uniform(spec.min_range, spec.max_range)))
            quantised = [round(d / QUANTUM) / QUANTA_PER_M for d in clusters]
            echoes[spec.name] = tuple(sorted([d for d in quantised if spec.min_range <= d <= spec.max_range])[:MAX_ECHOES])
            presence[spec.name] = bool(quantised) and min(quantised) < spec.min_range
        return SonarReading(stamp=stamp, echoes=echoes, presence=presence)

    def _clusters(self, hits: list[tuple[float, int]]) -> list[float]:
        """One transducer's echoes before noise: one per reflector, from its nearest point, those
        closer together than ``echo_gap`` merged into the nearest, nearest first."""
        nearest: dict[int, float] = {}
        get, inf = nearest.get, math.inf  # bound once: this loop runs for every hit of every reading
        for d, owner in hits:
            if d < get(owner, inf):
                nearest[owner] = d
        clusters: list[float] = []
        last = -inf
        for d in sorted(nearest.values()):
            if d - last > self.echo_gap:
                clusters.append(d)
                last = d
        return clusters
