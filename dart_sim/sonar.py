"""The NAO's two chest sonars, simulated by DART raycasts.

Each transducer is a cone (60 degrees) sampled by rays in three elevation rows (horizontal, and
tilted up and down so low boxes are seen); the floor and the robot's own body are not in the
raycast groups. A ray's hit is an echo candidate unless it meets the surface at grazing incidence
(ultrasound reflects away, no echo comes back). Each reflector (a wall piece, a box, another
robot) returns one echo, from its nearest accepted hit; echoes closer together than ``echo_gap``
merge; noise, 1 cm quantisation and the profile's range limits apply; at most 10 echoes, nearest
first. Below the minimum range the sonar reports presence only.

Profiles: ``source`` (the source document: presence below 0.15 m, nothing beyond 3 m), ``v5``
(Aldebaran NAO V5 documentation: 0.25 - 2.55 m) and ``v6`` (NAO V6: 0.20 - 0.80 m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import dartpy as dart
import numpy as np

from bt_nao.bodies.base import SonarReading, SonarSpec
from bt_nao.geometry import Pose2D

MAX_ECHOES = 10
QUANTUM = 0.01  # the sonar's resolution (m)
ROBOT_RADIUS = 0.2  # every shape of a NAO lies within this distance of its base axis (m)
SONAR_X, SONAR_Y, SONAR_Z, SONAR_YAW = 0.05, 0.04, 0.38, math.radians(25.0)


@dataclass(frozen=True)
class SonarProfile:
    name: str
    min_range: float
    max_range: float
    cone: float = math.radians(60.0)


PROFILES = {
    "source": SonarProfile("source", 0.15, 3.0),
    "v5": SonarProfile("v5", 0.25, 2.55),
    "v6": SonarProfile("v6", 0.20, 0.80),
}


def sonar_specs(profile: SonarProfile) -> tuple[SonarSpec, SonarSpec]:
    """The left and right transducers of a NAO, in the base frame (floor under the torso)."""
    return (
        SonarSpec("left", SONAR_X, SONAR_Y, SONAR_Z, SONAR_YAW, profile.cone, profile.min_range, profile.max_range),
        SonarSpec("right", SONAR_X, -SONAR_Y, SONAR_Z, -SONAR_YAW, profile.cone, profile.min_range, profile.max_range),
    )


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


def _rays_passing_near(origin: np.ndarray, dirs: np.ndarray, length: float, x: float, y: float, r: float) -> np.ndarray:
    """Which rays pass within ``r`` (horizontally) of the vertical axis through (x, y)."""
    dx, dy = x - origin[0], y - origin[1]
    hx, hy = dirs[:, 0], dirs[:, 1]
    hn2 = np.maximum(hx * hx + hy * hy, 1e-12)
    t = np.clip((dx * hx + dy * hy) / hn2, 0.0, length)
    return (dx - t * hx) ** 2 + (dy - t * hy) ** 2 <= r * r


class SonarArray:
    """The two sonars of one robot: ``measure`` raycasts the scene and returns a SonarReading."""

    def __init__(
        self,
        specs: tuple[SonarSpec, ...],
        n_rays: int = 24,
        max_incidence: float = math.radians(75.0),
        sigma: float = 0.01,
        echo_gap: float = 0.05,
    ):
        self.specs = specs
        self.n_rays = n_rays
        self.cos_max_incidence = math.cos(max_incidence)
        self.sigma = sigma
        self.echo_gap = echo_gap
        self.dirs = [cone_directions(s.yaw, s.cone, n_rays) for s in specs]
        self._option = dart.collision.RaycastOption()
        self._result = dart.collision.RaycastResult()
        self.owners: dict[int, int] = {}  # shape id -> reflector id (a robot's shapes are one reflector)
        self._cache_key: tuple | None = None
        self._cache_raw: list[list[float]] | None = None

    def _cast(self, origin: np.ndarray, dirs: np.ndarray, length: float, groups: list) -> list[tuple[float, int]]:
        """(distance, reflector id) of every ray's accepted hit, nearest over ``groups``; each
        group in ``groups`` is (group, mask of the rays worth casting against it)."""
        out = []
        res, opt = self._result, self._option
        ends = list(origin + dirs * length)
        dl = dirs.tolist()
        owners = self.owners
        for k in range(len(dl)):
            best, hit_best = math.inf, None
            for group, mask in groups:
                if mask is not None and not mask[k]:
                    continue
                res.clear()
                if group.raycast(origin, ends[k], opt, res):
                    hit = res.mRayHits[0]
                    if hit.mFraction * length < best:
                        best, hit_best = hit.mFraction * length, hit
            if hit_best is None:
                continue
            # a grazing hit sends no echo back, yet still shadows whatever lies behind it
            nx, ny, nz = hit_best.mNormal.tolist()
            dx, dy, dz = dl[k]
            if -(dx * nx + dy * ny + dz * nz) >= self.cos_max_incidence:
                owner = hit_best.mCollisionObject.getShape().getID()
                out.append((best, owners.get(owner, owner)))
        return out

    def raw(self, pose: Pose2D, static_group, others: list[tuple[Pose2D, object]]) -> list[list[tuple[float, int]]]:
        """Per transducer, the accepted (distance, reflector) of its rays from ``pose``; ``others``
        are the (pose, group) of other robots near enough to be seen. Cached while nothing moved."""
        key = (tuple(pose), tuple(tuple(p) for p, _ in others))
        if key == self._cache_key and self._cache_raw is not None:
            return self._cache_raw
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        raw = []
        for spec, dirs in zip(self.specs, self.dirs, strict=True):
            origin = np.array([pose.x + c * spec.x - s * spec.y, pose.y + s * spec.x + c * spec.y, spec.z])
            wdirs = dirs @ rot.T
            length = spec.max_range + 0.05
            groups: list[tuple[object, np.ndarray | None]] = [(static_group, None)]
            for p, g in others:
                mask = _rays_passing_near(origin, wdirs, length, p.x, p.y, ROBOT_RADIUS)
                if mask.any():
                    groups.append((g, mask))
            raw.append(self._cast(origin, wdirs, length, groups))
        self._cache_key, self._cache_raw = key, raw
        return raw

    def reading(self, raw: list[list[float]], stamp: float, rng: np.random.Generator | None) -> SonarReading:
        """Turn raw ray distances into echoes (noise from ``rng``; exact when ``rng`` is None)."""
        echoes: dict[str, tuple[float, ...]] = {}
        presence: dict[str, bool] = {}
        for spec, hits in zip(self.specs, raw, strict=True):
            nearest: dict[int, float] = {}
            for d, owner in hits:  # one echo per reflector, from its nearest point
                if d < nearest.get(owner, math.inf):
                    nearest[owner] = d
            clusters: list[float] = []
            for d in sorted(nearest.values()):
                if not clusters or d - clusters[-1] > self.echo_gap:
                    clusters.append(d)
            out = []
            near = False
            for d in clusters:
                if rng is not None and self.sigma > 0:
                    d = d + float(rng.normal(0.0, self.sigma))
                d = round(d / QUANTUM) * QUANTUM
                if d < spec.min_range:
                    near = True
                elif d <= spec.max_range:
                    out.append(round(d, 2))
            echoes[spec.name] = tuple(sorted(out)[:MAX_ECHOES])
            presence[spec.name] = near
        return SonarReading(stamp=stamp, echoes=echoes, presence=presence)
