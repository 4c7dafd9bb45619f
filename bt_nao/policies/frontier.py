"""The ``frontier`` policy: Yamauchi (1997) nearest-frontier exploration with explore_lite's cost.

Cost ``potential_scale`` x distance - ``gain_scale`` x frontier size, frontiers under
``min_frontier`` m ignored, on a 5 cm costmap (``block`` fine cells a side, explore_lite's usual
costmap resolution) made from the fine map: a block is occupied if any of its cells is H or XH,
else unknown if most of it is X, else free. It heads for the frontier cell nearest to the
frontier's centroid; surveys all four neighbours with a sonar sweep (XO over the footprint-wide
strip the sonar proves empty, ``sweep.sweep_update``); no adjacent-direction step and no
coordination.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from scipy import ndimage

from bt_nao.behaviours.context import RobotContext
from bt_nao.behaviours.policy import Pick
from bt_nao.geometry import Pose2D
from bt_nao.map import Cell
from bt_nao.map.cells import RESOLUTION
from bt_nao.map.updates import MapUpdate
from bt_nao.policies.reach import EIGHT, FOUR, region
from bt_nao.policies.seed import SeedPolicy
from bt_nao.policies.sweep import SweepTuning, sweep_update
from bt_nao.policies.tours import full_tour


@dataclass(frozen=True)
class FrontierTuning(SweepTuning):
    """The frontier policy's numbers (explore_lite's names where it has them)."""

    POSITIVE: ClassVar[tuple[str, ...]] = (*SweepTuning.POSITIVE, "block")

    # A sonar sweep marks XO as deep as the sonar proves empty, up to this far ahead of the footprint.
    max_free_reach: float = 0.9
    # cost = potential_scale * distance - gain_scale * size; frontiers shorter than min_frontier ignored.
    potential_scale: float = 1e-3
    gain_scale: float = 1.0
    min_frontier: float = 0.5
    # Fine cells per costmap cell, a side.
    block: int = 5


class FrontierPolicy(SeedPolicy):
    """Yamauchi's nearest frontier with explore_lite's cost (see the module docstring)."""

    name = "frontier"
    TUNING: ClassVar[type[FrontierTuning]] = FrontierTuning
    tuning: FrontierTuning

    def survey_update(self, ctx: RobotContext, pose: Pose2D, left: float, right: float) -> MapUpdate:
        return sweep_update(ctx, pose, left, right, self.tuning, self.tuning.max_free_reach)  # a sonar sweep, as Yamauchi's

    def choose_direction(self, ctx: RobotContext) -> float | None:
        return None

    def survey_plan(self, ctx: RobotContext) -> list[float]:
        """Ahead, one side, the other side, behind (see ``full_tour``)."""
        return full_tour(ctx.turned, self.tuning.survey_step)

    def costmap(self, ctx: RobotContext) -> tuple[np.ndarray, int, int] | None:
        """(states per block: 0 free, 1 unknown, 2 occupied, first block's fine i0, j0)."""
        b = ctx.map.bounds()
        if b is None:
            return None
        k = self.tuning.block
        i0, j0 = (b[0] // k) * k - k, (b[1] // k) * k - k
        i1, j1 = -(-b[2] // k) * k + k, -(-b[3] // k) * k + k
        cells = ctx.map.read(i0, j0, i1, j1).reshape((i1 - i0) // k, k, (j1 - j0) // k, k)
        occupied = ((cells == Cell.H) | (cells == Cell.XH)).any(axis=(1, 3))
        unknown = (cells == Cell.X).sum(axis=(1, 3)) * 2 > k * k
        return np.where(occupied, 2, np.where(unknown, 1, 0)), i0, j0

    def pick_target(self, ctx: RobotContext) -> Pick | None:
        made = self.costmap(ctx)
        if made is None:
            return None
        grid, i0, j0 = made
        reg = region(ctx, self.passable)
        reachable = reg.reach | reg.candidates
        given_up = ctx.given_up()  # never a target again (they may read as free to plan through)
        free = grid == 0
        frontier = free & ndimage.binary_dilation(grid == 1, structure=FOUR)
        labels, count = ndimage.label(frontier, structure=EIGHT)
        if count == 0:
            return None
        t = self.tuning
        k_block, block_m = t.block, t.block * RESOLUTION
        pose = ctx.pose()
        best, best_cost = None, math.inf
        for k in range(1, count + 1):
            cells = np.argwhere(labels == k)
            size = len(cells) * block_m
            if size < t.min_frontier:
                continue
            xs = (i0 + cells[:, 0] * k_block + k_block / 2) * RESOLUTION
            ys = (j0 + cells[:, 1] * k_block + k_block / 2) * RESOLUTION
            coarse = [ctx.coarse.cell_of(x, y) for x, y in zip(xs, ys, strict=True)]
            ok = [c for c in coarse if 0 <= c[0] - reg.i0 < reachable.shape[0]
                  and 0 <= c[1] - reg.j0 < reachable.shape[1] and reachable[c[0] - reg.i0, c[1] - reg.j0]
                  and c not in given_up]
            if not ok:
                continue
            cost = t.potential_scale * float(np.hypot(xs - pose.x, ys - pose.y).min()) - t.gain_scale * size
            if cost < best_cost:
                # explore_lite heads for the frontier's centroid; a curved frontier's centroid can
                # lie deep in known space, so take the frontier cell nearest to it (its "middle")
                k_mid = int(np.argmin(np.hypot(xs - xs.mean(), ys - ys.mean())))
                order = np.argsort(np.hypot(xs - xs[k_mid], ys - ys[k_mid]))
                best = next(coarse[int(n)] for n in order if coarse[int(n)] in ok)
                best_cost = cost
        return Pick(best) if best is not None else None
