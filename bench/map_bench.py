"""Map layer benchmark: the tiled map against the source's list-of-lists map, side by side.

Every row times our code and a baseline in this same process and prints the ratio:

- 10,000 FREE_SEGMENT updates (1 m walks, 30 cm body, random poses in a 10 m room): the tiled
  map vs the source's storage (a Python list of lists with two offsets, grown by inserting
  rows/columns, cells written in Python loops with the same centre-inside rule). The baseline
  is timed on a subset and scaled per update (it is ~100x slower); the subset's cells are
  checked equal to the tiled map's. Goal: tiled >= 20x faster.
- merging two 10 m x 10 m maps (goal < 50 ms), vs the list-of-lists merge in Python loops.
- memory of a 100 m x 100 m room 1% explored (robot tracks spread over the whole room) vs a
  dense uint8 array of its bounding box (goal <= 1/20).
- a route across a 20 m x 20 m coarse map (goal < 5 ms) vs a plain heapq Dijkstra.
- spiral search, worst case (the only unknown cell in the far corner), vs walking the spiral.
- coarse map update after one segment (incremental) vs recomputing the whole coarse map.

Usage: .venv/bin/python bench/map_bench.py [--subset N] [--markdown FILE]
"""

from __future__ import annotations

import argparse
import heapq
import math
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bt_nao.geometry import Pose2D  # noqa: E402
from bt_nao.map import CoarseMap, TiledMap, apply, plan_route, spiral_search  # noqa: E402
from bt_nao.map.cells import CELLS_PER_METRE, Cell  # noqa: E402
from bt_nao.map.raster import Rect  # noqa: E402
from bt_nao.map.search import spiral_order  # noqa: E402
from bt_nao.map.updates import MapUpdate, UpdateKind  # noqa: E402
from bt_nao.map.writers import SHAPES  # noqa: E402

# ----- the source's map, as the document describes it ---------------------------------------

class ListMap:
    """A list of x-lists of y-cells with offsets ``x0``/``y0`` (the index of coordinate 0),
    grown by inserting lists at the head or tail, cells written one by one in Python."""

    def __init__(self) -> None:
        self.cols: list[list[int]] = [[0]]
        self.x0 = self.y0 = 0

    def grow(self, i0: int, j0: int, i1: int, j1: int) -> None:
        """Make the half-open box addressable (inserting rows/columns as the source did)."""
        height = len(self.cols[0])
        if -i0 > self.x0:  # toward negative x: insert x-lists at the head
            n = -i0 - self.x0
            self.cols[0:0] = [[0] * height for _ in range(n)]
            self.x0 += n
        if i1 + self.x0 > len(self.cols):  # toward positive x: append x-lists
            self.cols.extend([0] * height for _ in range(i1 + self.x0 - len(self.cols)))
        if -j0 > self.y0:  # toward negative y: insert cells at the head of every y-list
            n = -j0 - self.y0
            for col in self.cols:
                col[0:0] = [0] * n
            self.y0 += n
        if j1 + self.y0 > len(self.cols[0]):  # toward positive y: append to every y-list
            n = j1 + self.y0 - len(self.cols[0])
            for col in self.cols:
                col.extend([0] * n)

    def write_rect(self, rect: Rect, state: int) -> None:
        i0, j0, i1, j1 = rect.cell_box
        self.grow(i0, j0, i1, j1)
        for i in range(i0, i1):
            col = self.cols[i + self.x0]
            dx = (i + 0.5) / CELLS_PER_METRE - rect.ox
            for j in range(j0, j1):
                dy = (j + 0.5) / CELLS_PER_METRE - rect.oy
                u = dx * rect.ux + dy * rect.uy
                v = dy * rect.ux - dx * rect.uy
                if rect.u0 - 1e-9 <= u <= rect.u1 + 1e-9 and rect.v0 - 1e-9 <= v <= rect.v1 + 1e-9:
                    k = j + self.y0
                    if col[k] < state:
                        col[k] = state

    def apply(self, update: MapUpdate) -> None:
        for rect, state in SHAPES[update.kind](update):
            self.write_rect(rect, int(state))

    def merge(self, other: ListMap) -> None:
        """Max-merge cell by cell (after growing to cover the other map)."""
        self.grow(-other.x0, -other.y0, len(other.cols) - other.x0, len(other.cols[0]) - other.y0)
        for a, col in enumerate(other.cols):
            mine = self.cols[a - other.x0 + self.x0]
            off = self.y0 - other.y0
            for b, value in enumerate(col):
                if mine[b + off] < value:
                    mine[b + off] = value

    def read(self, i0: int, j0: int, i1: int, j1: int) -> np.ndarray:
        out = np.zeros((i1 - i0, j1 - j0), dtype=np.uint8)
        for i in range(i0, i1):
            a = i + self.x0
            if 0 <= a < len(self.cols):
                for j in range(j0, j1):
                    b = j + self.y0
                    if 0 <= b < len(self.cols[a]):
                        out[i - i0, j - j0] = self.cols[a][b]
        return out


# ----- workloads ------------------------------------------------------------------------------

def segments(n: int, room: float, seed: int) -> list[MapUpdate]:
    """``n`` 1 m walks, 30 cm body, random start and heading, kept inside a ``room`` square."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        theta = float(rng.uniform(-math.pi, math.pi))
        x0, y0 = rng.uniform(0.2, room - 0.2, 2)
        x1 = float(np.clip(x0 + math.cos(theta), 0.2, room - 0.2))
        y1 = float(np.clip(y0 + math.sin(theta), 0.2, room - 0.2))
        out.append(MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(x1, y1, theta), Pose2D(float(x0), float(y0), theta)))
    return out


def tracks(room: float, explored: float, robots: int, seed: int) -> TiledMap:
    """Robots doing the source's loop (walk 1 m, survey 4 directions) from spread-out starts
    until ``explored`` of the room's cells are known."""
    rng = np.random.default_rng(seed)
    grid = TiledMap()
    target = explored * (room * CELLS_PER_METRE) ** 2
    poses = [Pose2D(*rng.uniform(1, room - 1, 2), float(rng.uniform(-math.pi, math.pi))) for _ in range(robots)]
    while True:
        for k, p in enumerate(poses):
            theta = p.theta + float(rng.choice([-math.pi / 2, 0.0, 0.0, math.pi / 2]))
            q = Pose2D(p.x, p.y, theta).ahead(1.0)
            if not (0.5 < q.x < room - 0.5 and 0.5 < q.y < room - 0.5):
                q = Pose2D(p.x, p.y, theta + math.pi).ahead(1.0)
            apply(grid, MapUpdate(UpdateKind.FREE_SEGMENT, q, Pose2D(p.x, p.y, q.theta)))
            for turn in range(4):
                apply(grid, MapUpdate(UpdateKind.SUSPECTED_FREE, Pose2D(q.x, q.y, q.theta + turn * math.pi / 2)))
            poses[k] = q
        if sum(v for c, v in grid.counts().items() if c != Cell.X) >= target:
            return grid


def room_with_boxes(size: float, seed: int) -> TiledMap:
    """A fully known ``size`` m square room: free floor, wall ring, a few box obstacles."""
    rng = np.random.default_rng(seed)
    n = int(size * CELLS_PER_METRE)
    cells = np.full((n, n), int(Cell.O), dtype=np.uint8)
    cells[:30], cells[-30:], cells[:, :30], cells[:, -30:] = Cell.H, Cell.H, Cell.H, Cell.H
    for _ in range(int(size * 2)):
        x, y = rng.integers(100, n - 160, 2)
        w, h = rng.integers(30, 90, 2)
        cells[x:x + w, y:y + h] = Cell.H
    cells[60:90, 60:90] = cells[-90:-60, -90:-60] = Cell.O  # keep start and goal corners free
    grid = TiledMap()
    grid.merge_array(-15, -15, cells)
    return grid


# ----- baselines for the coarse helpers -------------------------------------------------------

def heap_dijkstra(states: np.ndarray, s: tuple[int, int], t: tuple[int, int]) -> float:
    """Plain Python Dijkstra on a coarse array (8-connected, no corner cutting, H/XH blocked),
    on nested lists of ints (not numpy scalars) so that the baseline is not needlessly slow."""
    w, h = states.shape
    grid = states.tolist()
    blocked = {int(Cell.H), int(Cell.XH)}

    def ok(a: int, b: int) -> bool:
        return 0 <= a < w and 0 <= b < h and grid[a][b] not in blocked

    dist = {s: 0.0}
    heap = [(0.0, s)]
    while heap:
        d, c = heapq.heappop(heap)
        if c == t:
            return d
        if d > dist[c]:
            continue
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                n = (c[0] + dx, c[1] + dy)
                if (dx or dy) and ok(*n) and (not (dx and dy) or (ok(c[0] + dx, c[1]) and ok(c[0], c[1] + dy))):
                    nd = d + math.hypot(dx, dy)
                    if nd < dist.get(n, math.inf):
                        dist[n] = nd
                        heapq.heappush(heap, (nd, n))
    return math.inf


def walk_spiral(coarse: CoarseMap, start: tuple[int, int], targets: set[Cell], radius: int):
    for dx, dy in spiral_order(radius):
        if coarse.state(start[0] + dx, start[1] + dy) in targets:
            return (start[0] + dx, start[1] + dy)
    return None


# ----- timing and the table -------------------------------------------------------------------

def best_of(fn: Callable[[], object], repeat: int) -> float:
    """The fastest of ``repeat`` runs, seconds (the least disturbed by the other processes)."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def fmt_time(s: float) -> str:
    if s < 1e-3:
        return f"{s * 1e6:.0f} us"
    return f"{s * 1e3:.2f} ms" if s < 1 else f"{s:.2f} s"


def fmt_bytes(b: float) -> str:
    return f"{b / 2**20:.1f} MiB"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--updates", type=int, default=10_000)
    ap.add_argument("--subset", type=int, default=200, help="updates timed on the list-of-lists baseline")
    ap.add_argument("--markdown", type=Path, help="also write the table as markdown to this file")
    args = ap.parse_args()
    rows: list[tuple[str, str, str, str, str, str]] = []

    def row(name: str, ours: str, base: str, ratio: float, goal: str, met: bool) -> None:
        rows.append((name, ours, base, f"{ratio:.1f}x", goal, "yes" if met else "NO"))
        print(f"  {name}: ours {ours}, baseline {base}, ratio {ratio:.1f}x, goal {goal}: {'met' if met else 'NOT met'}",
              flush=True)

    # 1. free segments: the two maps take turns, chunk by chunk, and CPU time is counted, so
    #    that other processes on the machine slow both sides alike.
    ups = segments(args.updates, 10.0, seed=1)
    grid, grid_sub, base = TiledMap(), TiledMap(), ListMap()
    rounds = 10
    t_tiled = t_base = 0.0
    for r in range(rounds):
        chunk = ups[r * len(ups) // rounds:(r + 1) * len(ups) // rounds]
        t = time.process_time()
        for u in chunk:
            apply(grid, u)
        t_tiled += time.process_time() - t
        sub = ups[r * args.subset // rounds:(r + 1) * args.subset // rounds]
        t = time.process_time()
        for u in sub:
            base.apply(u)
        t_base += time.process_time() - t
        for u in sub:
            apply(grid_sub, u)
    t_tiled, t_base = t_tiled / len(ups), t_base / args.subset
    box = grid_sub.bounds()
    same = np.array_equal(base.read(*box), grid_sub.read(*box))
    row(f"free segment, per update ({args.updates} tiled; baseline {args.subset}, scaled"
        f"{'; same cells' if same else '; CELLS DIFFER'})",
        f"{t_tiled * 1e6:.0f} us", f"{t_base * 1e6:.0f} us", t_base / t_tiled, ">= 20x faster",
        t_base / t_tiled >= 20 and same)
    print(f"    whole run (CPU time): tiled {fmt_time(t_tiled * len(ups))}, baseline ~{fmt_time(t_base * len(ups))} (scaled)")

    # 2. merge two 10 m x 10 m maps
    a, b = TiledMap(), TiledMap()
    for u in segments(3000, 10.0, seed=2):
        apply(a, u)
    for u in segments(3000, 10.0, seed=3):
        apply(b, u)
    t_merge = best_of(lambda: a.copy().merge(b), 5) - best_of(a.copy, 5)
    la, lb = ListMap(), ListMap()
    for m, lm in ((a, la), (b, lb)):
        arr, i0, j0 = m.to_array()
        lm.grow(i0, j0, i0 + arr.shape[0], j0 + arr.shape[1])
        for i in range(arr.shape[0]):
            lm.cols[i0 + i + lm.x0][j0 + lm.y0:j0 + lm.y0 + arr.shape[1]] = arr[i].tolist()
    t_lmerge = best_of(lambda: la.merge(lb), 1)
    row("merge two 10 m x 10 m maps", fmt_time(t_merge), fmt_time(t_lmerge), t_lmerge / t_merge, "< 50 ms",
        t_merge < 0.05)

    # 3. memory of a 100 m room, 1% explored
    sparse = tracks(100.0, 0.01, robots=8, seed=4)
    dense_room = (100 * CELLS_PER_METRE) ** 2
    b0 = sparse.bounds()
    dense_box = (b0[2] - b0[0]) * (b0[3] - b0[1])
    mem = sparse.memory_bytes()
    row(f"memory, 100 m room 1% explored ({len(sparse)} tiles; explored box "
        f"{(b0[2] - b0[0]) / 100:.0f} m x {(b0[3] - b0[1]) / 100:.0f} m)",
        fmt_bytes(mem), fmt_bytes(dense_room), dense_room / mem, "<= 1/20 of dense", mem * 20 <= dense_room)
    small = TiledMap(tile_cells=60)
    small.merge(sparse)
    print(f"    with 60-cell (0.6 m) tiles instead of 120: {fmt_bytes(small.memory_bytes())}, "
          f"1/{dense_room / small.memory_bytes():.0f} of the dense room")
    blob = TiledMap()
    blob.raise_mask(0, 0, np.ones((1000, 1000), dtype=bool), Cell.O)  # 1% as one 10 m x 10 m patch
    print(f"    the same 1% as one compact 10 m x 10 m patch: {fmt_bytes(blob.memory_bytes())}, "
          f"1/{dense_room / blob.memory_bytes():.0f} of the dense room")
    print(f"    vs a dense array of the explored cells' own bounding box: {fmt_bytes(dense_box)}, "
          f"1/{dense_box / mem:.0f}; the source's lists (8-byte pointers) would need ~{fmt_bytes(8 * dense_box)}")

    # 4. route across a 20 m x 20 m coarse map
    room = room_with_boxes(20.0, seed=5)
    coarse = CoarseMap(room)
    t_full = best_of(lambda: CoarseMap(room).update(), 3)
    coarse.update()
    start = Pose2D(*CoarseMap.centre(2, 2), 0.0)
    cb = coarse.bounds()
    goal = (cb[2] - 3, cb[3] - 3)
    route = plan_route(coarse, start, goal)
    assert route is not None and not route.cut, "the benchmark room must have a route"
    t_route = best_of(lambda: plan_route(coarse, start, goal), 20)
    states = coarse.read(*cb)
    t_heap = best_of(lambda: heap_dijkstra(states, (2 - cb[0], 2 - cb[1]), (goal[0] - cb[0], goal[1] - cb[1])), 3)
    assert math.isclose(heap_dijkstra(states, (2 - cb[0], 2 - cb[1]), (goal[0] - cb[0], goal[1] - cb[1])), route.cost)
    row(f"route across 20 m x 20 m ({cb[2] - cb[0]}x{cb[3] - cb[1]} coarse, {len(route.cells)} cells)",
        fmt_time(t_route), fmt_time(t_heap), t_heap / t_route, "< 5 ms", t_route < 0.005)

    # 5. spiral search, worst case: a fully known 20 m map whose only cell to explore (XO) is in
    #    the corner opposite the robot (X outside the map is not a target here, or it would be
    #    found at once just beyond the nearest edge).
    far = (cb[2] - 2, cb[3] - 2)
    known = np.full((30 * (cb[2] - cb[0]), 30 * (cb[3] - cb[1])), int(Cell.O), dtype=np.uint8)
    fi, fj = 30 * (far[0] - cb[0]), 30 * (far[1] - cb[1])
    known[fi:fi + 30, fj:fj + 30] = Cell.XO
    known_map = TiledMap()
    known_map.merge_array(30 * cb[0] - 15, 30 * cb[1] - 15, known)
    known_coarse = CoarseMap(known_map)
    targets = (Cell.XO, Cell.XH)
    assert spiral_search(known_coarse, (2, 2), targets=targets) == far
    t_spiral = best_of(lambda: spiral_search(known_coarse, (2, 2), targets=targets), 20)
    t_walk = best_of(lambda: walk_spiral(known_coarse, (2, 2), set(targets), 200), 3)
    row(f"spiral search, worst case ({cb[2] - cb[0]}x{cb[3] - cb[1]} coarse)", fmt_time(t_spiral),
        fmt_time(t_walk), t_walk / t_spiral, "< 10 ms", t_spiral < 0.01)

    # 6. coarse update after one new segment, on a 20 m map that is partly explored
    partial = TiledMap()
    for u in segments(1500, 20.0, seed=6):
        apply(partial, u)
    t_full = best_of(lambda: CoarseMap(partial).update(), 3)
    samples = []
    for k, u in enumerate(segments(20, 20.0, seed=7)):
        grid6 = partial.copy()
        c6 = CoarseMap(grid6)
        c6.update()
        assert apply(grid6, u), f"segment {k} changed nothing"
        t = time.perf_counter()
        c6.update()
        samples.append(time.perf_counter() - t)
    t_inc = statistics.median(samples)
    row(f"coarse update after one segment (20 m map, {len(partial)} tiles; median of 20)", fmt_time(t_inc),
        fmt_time(t_full), t_full / t_inc, "faster than full", t_inc < t_full)

    header = ("measure", "ours", "baseline", "ratio", "goal", "met")
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    print("\n" + "\n".join(lines))
    if args.markdown:
        args.markdown.write_text("\n".join(lines) + "\n")
    return 0 if all(r[-1] == "yes" for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
