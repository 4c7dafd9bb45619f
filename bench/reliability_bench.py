"""Reliability benchmark: every fault scenario (bt_nao.tools.fault_run) over many seeds, and the
report docs/reliability.md generated from the figures.

Each scenario runs a whole two-robot exploration of a small room (bench/rooms/small.json) on the deterministic
loopback bus, noise off and/or at the default noise level; the baseline of the same run is the
``clean`` scenario (no fault) with the same seeds: every row gives its finish time as a ratio to
the clean one. Each run's figures go into docs/reliability.json (merged with what is there, keyed
by scenario, noise and seed), and docs/reliability.md is regenerated from the whole file, so a
rerun of one scenario updates its rows only.

Usage: .venv/bin/python bench/reliability_bench.py [--seeds N] [--noise off|on|both]
           [--scenarios a,b,...] [--jobs J] [--report-only]
"""

from __future__ import annotations

import argparse
import json
import logging
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bt_nao.tools.fault_run import Event, Scenario, run_scenario  # noqa: E402

ROOM = REPO / "bench" / "rooms" / "small.json"  # 3 m x 2.5 m, one box: a run takes ~10 s
RESULTS = REPO / "docs" / "reliability.json"
REPORT = REPO / "docs" / "reliability.md"
FUZZ_TABLE = REPO / "docs" / "fuzz_table.md"  # written by bench/fuzz_bench.py --out
KEY = b"reliability-bench-team-key"
MIN_COVERAGE = 0.98
NOISE_MARGIN = 0.02  # a faulty run's coverage may be this much below the clean run's (same seed)

#: name -> (what it does, scenario keyword arguments)
SCENARIOS: dict[str, tuple[str, dict]] = {
    "clean": ("no fault (the baseline)", {}),
    "loss10": ("10 % of packets lost, every channel", {"loss": 0.10}),
    "loss30": ("30 % of packets lost, every channel", {"loss": 0.30}),
    "duplicate": ("20 % of packets delivered twice", {"duplicate": 0.20}),
    "reorder": ("20 % of packets held back up to 100 ms (overtaken)", {"reorder": 0.20, "delay": 0.05}),
    "delay": ("every packet 200 ms late", {"delay": 0.20}),
    "all": ("10 % loss, 10 % duplicated, 10 % reordered, 50 ms delay", {"loss": 0.1, "duplicate": 0.1, "reorder": 0.1, "delay": 0.05}),
    "partition": ("nao2 cut off from nao1 and control from 100 s to 250 s", {
        "events": (Event(100.0, "partition", groups=(("nao1", "control"), ("nao2",))), Event(250.0, "heal"))}),
    "crash": ("nao2's process dies at 200 s, restarts with an empty map at 230 s (10 % loss)", {
        "loss": 0.1, "events": (Event(200.0, "crash", "nao2"), Event(230.0, "restart", "nao2"))}),
    "robot_lost": ("nao2 dies for good, the first time from 200 s on that it holds a target claim (its body stays)", {"events": (Event(200.0, "kill", "nao2"),)}),
    "control_late": ("no control agent until 300 s (an operator gives the start order)", {
        "control_late": True, "events": (Event(300.0, "control_up"),)}),
    "control_restart": ("the control agent dies at 150 s, restarts empty at 250 s (10 % loss)", {
        "loss": 0.1, "events": (Event(150.0, "control_down"), Event(250.0, "control_up"))}),
    "garbage": ("no key; a hostile publisher: 50 random or truncated packets/s on every channel", {
        "events": (Event(1.0, "attack", "garbage"),)}),
    "keyed": ("team key, no attack (the attacked runs' baseline)", {"key": KEY}),
    "forged": ("team key; 50 packets/s/channel: garbage, bit flips, forged updates, replays, alterations", {
        "key": KEY, "events": (Event(1.0, "attack", "forge"),)}),
}
ATTACKS = ("garbage", "keyed", "forged")


FINDINGS = """
## What the scenarios found, and the fixes

- **A lost start order stranded a robot.** The control agent gave the order once; in the first
  30 %-loss run tried (tiny room, seed 1) nao1 never heard it and the team never finished. The control agent now sends
  the order again, to that robot alone, to any robot it hears in Initial after the start (at
  most once a second); this also starts a restarted robot.
- **A restarted robot would negotiate again** from where it stands: its odometry has moved, so
  the rules could pick another winner and another frame, corrupting the map. New
  `negotiation_t` step WELCOME (a constant: the fingerprint is unchanged): a teammate done
  negotiating answers an INIT_NEGO (carrying a nonce of the sender's life) with the winner and
  the INIT_NEGO odometry of the robot's first life; the robot adopts them
  (`Negotiation.adopt`) and takes the very same frame. A robot done negotiating answers an
  INIT_NEGO with the WELCOME only: it also re-sent its own INIT_NEGO (as to a peer still
  negotiating), and a restarted robot whose WELCOME was lost then negotiated a frame of its
  own, its READY disagreed with the teammate's and it started over with a new nonce for good
  (2026-12-25: crash seeds 4, 7 and 8 never finished on 312aba7, seed 4 on 8a3646c as well;
  the tables had been made before the loss pattern hit it).
- **A restarted robot lost its pose estimate.** Welcomed back into the frame, it started again
  from the raw odometry through the frame, with every error the estimator had taken out since
  the start: crash seed 10 at the default noise level, nao2 4.4 degrees and 6-18 cm off after
  the restart (0.3 degree, 1.5 cm before it), the run ended at 644 s with coverage 0.927
  against the clean run's 0.958. Every robot now keeps its estimate in a checkpoint file every
  second (`bt_nao/agents/checkpoint.py`; `bt-nao run --checkpoint FILE`) and a restarted one
  resumes it: seed 10 0.955 at 701 s; the default level's crash coverage min 0.927 -> 0.946,
  within 0.02 of the clean run in 10 of 10. The record keeps the gyro's bias too, so the
  restarted robot no longer stands 60 s to calibrate again: coverage min / mean 0.949 / 0.960,
  finish ratio to the clean runs 1.00 (0.99 before the fix, 0.84 with the pose alone) (2026-12-25).
- **Silent teammates were not named.** A negotiation leaf waiting more than
  `Tuning.nego_timeout` (30 s) now logs one warning naming the missing robot(s) and shows it in
  its feedback; it keeps re-sending.
- **Two robots with one name** each ignored the other's messages as their own echoes. The Link
  now remembers what it sent; a fresh message in its name that it did not send (and is not a
  stale or a few-bytes-altered copy of one of its own) sets `Link.name_clash`; the robot stops,
  logs the clash, tells the team (chat, and a last pose so the twin learns it too) and stays
  silent: no map update from either twin.
- **A truncated packet passed the strict decoder.** A `map_tiles_t` cut inside its last byte
  array decodes short and re-encodes to the same short bytes; `decode_strict` now checks every
  array against its length field. (Found by the flood: a truncated copy of a robot's own tile
  message then looked like a twin's.)
- **A flood could hold an agent in `LcmBus.handle` for ever.** It drained "everything
  received"; on a loaded machine the flood test's packets arrived faster than the agents
  handled them, and the run made no progress for 13 minutes. `handle` now dispatches at most
  `MAX_BATCH` (1000) packets per call, then the agent ticks.
- **A finite but huge coordinate crashed the map writers.** A decoded update with a pose at
  -3.6e307 m overflowed the geometry (OverflowError in a handler); the writers now reject a
  coordinate or size beyond 1e300 m with a ValueError like any other bad field, and the control
  agent's update handler logs and drops an invalid update instead of raising.

## Also checked (tests)

- A real-LCM run (udpm, `ttl=0`) flooded by another process with ~50 garbage, truncated or
  bit-flipped packets per second per channel finishes with coverage >= 0.95
  (`tests/integration/test_lcm_flood.py`).
- A recorder killed with SIGKILL mid-run leaves a log whose events are a gapless prefix of what
  was published and replays to the map of those events; a log cut at every byte replays
  exactly the events wholly before the cut (`tests/comms/test_log_durability.py`).
- Negotiation: a lost INIT_NEGO or READY is re-sent until answered and the silent robot named
  after the timeout; exact ties (three STEP2 rounds) under 30 % loss agree; twin names stop both
  twins (`tests/behaviours/test_negotiation_faults.py`).
- Real processes over real LCM (udpm, `ttl=0`): `naoqi-sim`, two `bt-nao run --body naoqi`,
  `bt-nao control` and `bt-nao record`; nao2's `bt-nao run` is SIGKILLed mid-run and started
  again (it rejoins by WELCOME: same winner, its first life's odometry, no STEP2), then `bt-nao
  control` is SIGKILLed and started again; both robots finish and the restarted control agent's
  saved map equals the map rebuilt from everything the robots published, cell for cell
  (`tests/integration/test_process_crash.py`; 3 of 3 runs, 79-83 s wall, coverage 0.969-0.975).

## Not covered here

- Without a team key, a bit-flipped copy that still decodes cannot be told from the real
  message (LCM has no checksum): the `garbage` scenario is random and truncated packets only;
  bit flips, forgeries and replays are the keyed `forged` scenario's. Such a copy can put a
  mark up to the map's 200 m extent away (a flipped mantissa bit of a pose, a tile index): the
  flood test once crawled at under 1x real time, its robots' planning window 200 m x 190 m
  and every target pick reading 377 M cells (traced with py-spy, 2026-12-24). The frontier
  search now reads only the candidates' box; what remains, measured by one FREE mark put into
  both robots' maps at the start of the tiny room (noise off, loopback): at 60 m the run takes
  885 simulated s for 294 and 33 s of wall for 3.8 (coverage 0.993 for 0.971: the far frontier
  is reachable through unknown ground until the room is walled in, so the targets change; not
  traced further); at 150 m 116 s of wall. Since 2026-12-25 a received change must be
  plausible (`bt_nao/map/plausible.py`, `docs/protocol.md`): observation-sized (at most 15 m)
  and within 2 m of a tile the receiver holds or of its sender's last reported position;
  anything else is refused and counted (`refused`, `far_tiles`). Every single-bit flip of a
  real update now leaves a 4 x 3 m room's map within 10.2 m of the origin (35 m without), and
  the flood test keeps every copy of the map within one observation of its 2 m room. A flip
  that moves a mark by less than the gap still passes: that is the team key's job.
- If every robot restarts at once, nobody can WELCOME them: they negotiate a new frame.
"""


def scenario(name: str, noise: bool) -> Scenario:
    return Scenario(name, ROOM, noise=noise, max_time=5000.0, **SCENARIOS[name][1])


def _run(job: tuple[str, bool, int]) -> dict:
    logging.disable(logging.ERROR)  # thousands of rate-limited warnings in the attacked runs
    name, noise, seed = job
    result = run_scenario(scenario(name, noise), seed)
    figures = {k: v for k, v in vars(result).items() if k not in ("maps", "lives", "orphaned")}
    figures["noise"] = noise
    if name == "crash":
        lives = result.lives["nao2"]
        figures["rejoined"] = len(lives) == 2 and lives[1][1] == result.winner and lives[1][0] == lives[0][0]
    if name == "robot_lost":
        target, held = result.orphaned["nao2"]
        figures["orphaned_claim"] = list(target) if target else None
        figures["claim_lapsed"] = not held
    figures["map_digest"] = _digest(result.maps.get("control"))
    return figures


def _digest(grid) -> str:
    import hashlib

    h = hashlib.blake2b(digest_size=8)
    for key, digest in sorted(grid.digests().items()) if grid is not None else ():
        if grid.tile(key).any():
            h.update(repr(key).encode() + digest)
    return h.hexdigest()


def _load() -> dict[str, dict]:
    return json.loads(RESULTS.read_text()) if RESULTS.exists() else {}


def _key(name: str, noise: bool, seed: int) -> str:
    return f"{name}/{'noise' if noise else 'exact'}/{seed}"


def report(results: dict[str, dict]) -> str:
    """docs/reliability.md from every result (see the module docstring)."""
    lines = [
        "# Reliability: faults, bad input and attacks",
        "",
        "Generated by `bench/reliability_bench.py` (figures in `docs/reliability.json`); rerun it to",
        "update. Each run is a whole two-robot exploration of a small room",
        "(`bench/rooms/small.json`, 3 m x 2.5 m, one box) on the deterministic loopback bus",
        "(`bt_nao/comms/loopback.py`: seeded loss, duplication, reordering and delay on every",
        "channel at once, partitions that heal), driven by `bt_nao/tools/fault_run.py`. A run ends",
        "when every live robot has finished and then every copy of the map (each live robot's and",
        "the control agent's) has the same root hash, the sync alone talking (faults still on), at",
        "most 60 s more. *Divergent cells* is the most cells any copy differs from the control",
        "agent's map by, counted cell for cell at the end; *converge* is the simulated time from the",
        "last robot finishing to every copy equal; *finish ratio* is the mean finish time against",
        "the `clean` scenario with the same seeds and noise (the baseline of the same run).",
        "*Rejected* are messages the links dropped as unsigned, badly signed or replayed (or a",
        "replayed or altered copy of their own), *undecodable* the packets no decoder accepted.",
        "At the default noise level even the clean runs cover less than 0.98 (the estimate drifts",
        "and free marks shrink by its uncertainty: `docs/localisation.md`), so there a fault is",
        "measured against the clean run with the same seed.",
        "",
    ]
    for noise in (False, True):
        rows = [r for r in results.values() if r["noise"] is noise]
        if not rows:
            continue
        lines += [f"## {'At the default noise level' if noise else 'Noise off'}", "",
                  "| scenario | what | runs | seeds | finished | converged | coverage min / mean | "
                  "divergent cells (max) | rejected (mean) | undecodable (mean) | converge max (s) | "
                  "finish (s, mean) | finish ratio |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        clean = {r["seed"]: r["finish_time"] for r in rows if r["scenario"] == "clean"}
        for name, (what, _) in SCENARIOS.items():
            runs = sorted((r for r in rows if r["scenario"] == name), key=lambda r: r["seed"])
            if not runs:
                continue
            cov = [r["coverage"] for r in runs]
            finish = statistics.mean(r["finish_time"] for r in runs)
            base = [clean[r["seed"]] for r in runs if r["seed"] in clean]
            ratio = f"{finish / statistics.mean(base):.2f}" if base else "-"
            seeds = f"{runs[0]['seed']}-{runs[-1]['seed']}"
            lines.append(
                f"| {name} | {what} | {len(runs)} | {seeds} | {sum(r['finished'] for r in runs)} | "
                f"{sum(r['converged'] for r in runs)} | {min(cov):.3f} / {statistics.mean(cov):.3f} | "
                f"{max(r['divergent_cells'] for r in runs)} | {statistics.mean(r['rejected'] for r in runs):.0f} | "
                f"{statistics.mean(r['undecodable'] for r in runs):.0f} | "
                f"{max(r['converge_time'] for r in runs):.1f} | {finish:.0f} | {ratio} |")
        lines += ["", *_checks(rows), ""]
    if FUZZ_TABLE.exists():
        lines += ["## Fuzzing", "",
                  "`bench/fuzz_bench.py` (`bt_nao/tools/fuzz.py`): mutated, truncated and random inputs for",
                  "every decoder and loader. *Packet* targets go through the whole receive path of a real",
                  "robot agent, a control agent and a keyed link (decode, verify, handlers, map writers);",
                  "*rejected* means the documented way (a counted bus rejection, an `InputError` naming",
                  "the file), *crashes* anything else raised; *slowest* would show a hang; *ratio* is the",
                  "time per case against the target's valid input in the same run.", "",
                  FUZZ_TABLE.read_text().strip(), ""]
    lines += [line for line in FINDINGS.strip("\n").splitlines()]
    return "\n".join(lines) + "\n"


def _checks(rows: list[dict]) -> list[str]:
    """The scenario-specific checks, one line each, with the runs that failed them."""
    out = []

    def line(text: str, bad: list[dict], total: int) -> None:
        failed = ", ".join(f"{r['scenario']} seed {r['seed']}" for r in bad[:8]) + (", ..." if len(bad) > 8 else "")
        out.append(f"- {text}: {total - len(bad)} of {total}" + (f" (not: {failed})" if bad else ""))

    main = [r for r in rows if r["scenario"] not in ATTACKS]
    line("finished, converged and 0 divergent cells",
         [r for r in main if not (r["finished"] and r["converged"] and r["divergent_cells"] == 0)], len(main))
    line(f"coverage >= {MIN_COVERAGE}", [r for r in main if r["coverage"] < MIN_COVERAGE], len(main))
    clean = {r["seed"]: r for r in rows if r["scenario"] == "clean"}
    paired = [r for r in main if r["scenario"] != "clean" and r["seed"] in clean]
    line(f"coverage within {NOISE_MARGIN} of the clean run with the same seed",
         [r for r in paired if r["coverage"] < clean[r["seed"]]["coverage"] - NOISE_MARGIN], len(paired))
    crash = [r for r in rows if r["scenario"] == "crash"]
    if crash:
        line("crash: the restarted nao2 was welcomed (no second negotiation) into the very same map frame",
             [r for r in crash if not r.get("rejoined")], len(crash))
    lost = [r for r in rows if r["scenario"] == "robot_lost"]
    if lost:
        held = [r for r in lost if r.get("orphaned_claim")]
        line(f"robot lost: it held a claim when it died in {len(held)} of {len(lost)} runs; the claim lapsed "
             "for the survivor", [r for r in held if not r.get("claim_lapsed")], len(held))
    keyed = {r["seed"]: r for r in rows if r["scenario"] == "keyed"}
    forged = [r for r in rows if r["scenario"] == "forged"]
    if forged:
        line("forged (team key): every attack packet rejected and the final map equal to the unattacked "
             "keyed run's with the same seed",
             [r for r in forged if r["seed"] not in keyed or r["map_digest"] != keyed[r["seed"]]["map_digest"]
              or r["rejected"] + r["undecodable"] < r["attack_packets"]], len(forged))
    garbage = [r for r in rows if r["scenario"] == "garbage"]
    if garbage:
        line("garbage (no key): every packet counted undecodable, the final map equal to the clean run's",
             [r for r in garbage if r["seed"] not in clean or r["map_digest"] != clean[r["seed"]]["map_digest"]
              or r["undecodable"] < r["attack_packets"]], len(garbage))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=1)
    parser.add_argument("--noise", choices=("off", "on", "both"), default="both")
    parser.add_argument("--scenarios", default=",".join(SCENARIOS), help="comma-separated names")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--report-only", action="store_true")
    args = parser.parse_args()
    results = _load()
    if not args.report_only:
        names = [n for n in args.scenarios.split(",") if n]
        unknown = [n for n in names if n not in SCENARIOS]
        if unknown:
            parser.error(f"unknown scenario(s) {unknown}: one of {', '.join(SCENARIOS)}")
        noises = {"off": [False], "on": [True], "both": [False, True]}[args.noise]
        jobs = [(n, noise, s) for noise in noises for n in names
                for s in range(args.first_seed, args.first_seed + args.seeds)]
        start = time.monotonic()
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            for job, figures in zip(jobs, pool.map(_run, jobs), strict=True):
                results = _load()  # another bench process may have written meanwhile
                results[_key(*job)] = figures
                RESULTS.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
                print(f"{job[0]:>16} {'noise' if job[1] else 'exact'} seed {job[2]:>2}: finished {figures['finished']} "
                      f"coverage {figures['coverage']:.3f} divergent {figures['divergent_cells']} "
                      f"rejected {figures['rejected']} converge {figures['converge_time']:.1f} s "
                      f"finish {figures['finish_time']:.0f} s wall {figures['wall_time']:.0f} s "
                      f"[{time.monotonic() - start:.0f} s]", flush=True)
    REPORT.write_text(report(results))
    print(REPORT.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
