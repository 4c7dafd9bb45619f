"""Synthetic sensor data for the estimator tests: a known room of 1 cm walls and exact
nearest-in-cone echoes (brute force, independent of any estimator's ray marching)."""

from __future__ import annotations

import math

import numpy as np

from bt_nao.bodies.base import SonarReading
from bt_nao.geometry import Pose2D
from bt_nao.map import Cell, TiledMap
from dart_sim.sonar import PROFILES, sonar_specs

SPECS = sonar_specs(PROFILES["source"])


def room_map(top_right_x: float = 3.0) -> tuple[TiledMap, np.ndarray]:
    """A 4 m x 3 m room of 1 cm walls from (-1, -1), and the wall cells' centres; the wall x = 3
    may be turned about its foot (3, -1) so that its top ends at ``top_right_x`` (a room whose
    walls do not quite meet at right angles)."""
    m = TiledMap()
    corners = ((-1, -1), (3, -1), (top_right_x, 2), (-1, 2), (-1, -1))
    for (x0, y0), (x1, y1) in zip(corners[:-1], corners[1:], strict=True):
        n = int(max(abs(x1 - x0), abs(y1 - y0)) * 100) + 1
        xs, ys = np.linspace(x0, x1, n), np.linspace(y0, y1, n)
        m.raise_cells(np.floor(xs * 100).astype(int), np.floor(ys * 100).astype(int), Cell.H)
    cells = np.argwhere(m.read(-200, -200, 500, 500) == Cell.H) - 200
    return m, (cells + 0.5) / 100.0


def reading(pose: Pose2D, walls: np.ndarray, stamp: float) -> SonarReading:
    """Exact nearest-in-cone echoes (1 cm steps) of both transducers at ``pose``: brute force
    over every wall cell, independent of the estimator's ray marching."""
    echoes = {}
    for spec in SPECS:
        mx, my = pose.transform_point(spec.x, spec.y)
        d = walls - (mx, my)
        r = np.hypot(d[:, 0], d[:, 1])
        bearing = np.arctan2(d[:, 1], d[:, 0]) - (pose.theta + spec.yaw)
        inside = np.abs((bearing + math.pi) % (2 * math.pi) - math.pi) <= spec.cone / 2
        echoes[spec.name] = (round(float(r[inside].min()), 2),) if inside.any() else ()  # () : nothing in the cone
    return SonarReading(stamp, echoes, {s.name: False for s in SPECS})
