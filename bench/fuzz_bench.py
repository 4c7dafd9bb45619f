"""Fuzz benchmark: at least 100,000 mutated, truncated and random inputs through every decoder
and loader (``bt_nao.tools.fuzz``: LCM packets of every type through a real robot agent's,
control agent's and keyed link's receive path; room files; map YAML/PGM; tree XML; event logs).

Prints one row per target: cases, accepted, rejected (the documented way: a counted bus
rejection or an InputError), crashes (anything else raised: must be 0), the slowest case (a
hang would show here) and the time per case against the baseline of the same run: the target's
valid seed input, fed as often.

Usage: .venv/bin/python bench/fuzz_bench.py [--cases N] [--seed S] [--markdown]
"""

from __future__ import annotations

import argparse
import logging
import random
import sys
import time
import traceback
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bt_nao.tools.fuzz import mutate, targets  # noqa: E402


def _row(target, cases: int, rng: random.Random) -> list[object]:
    start = time.perf_counter()
    for _ in range(max(1, cases // 10)):
        target.run(target.seeds[0])
    valid = (time.perf_counter() - start) / max(1, cases // 10)
    accepted = rejected = crashes = 0
    slowest = 0.0
    start = time.perf_counter()
    for _ in range(cases):
        data = mutate(rng, rng.choice(target.seeds))
        t0 = time.perf_counter()
        try:
            if target.run(data):
                accepted += 1
            else:
                rejected += 1
        except Exception:
            crashes += 1
            if crashes <= 3:
                print(f"CRASH in {target.name} on {data[:64]!r}...", file=sys.stderr)
                traceback.print_exc()
        slowest = max(slowest, time.perf_counter() - t0)
    per_case = (time.perf_counter() - start) / cases
    return [target.name, cases, accepted, rejected, crashes, f"{slowest * 1e3:.1f}", f"{per_case * 1e6:.0f}",
            f"{valid * 1e6:.0f}", f"{per_case / valid:.2f}"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=100_000, help="total cases over all targets")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--markdown", action="store_true")
    parser.add_argument("--out", default=None, metavar="FILE",
                        help="also write the markdown table there (docs/fuzz_table.md: the reliability report includes it)")
    args = parser.parse_args()
    logging.getLogger("bt_nao").setLevel(logging.CRITICAL)  # a warning per bad packet otherwise
    all_targets = targets()
    per_target = -(-args.cases // len(all_targets))
    rng = random.Random(args.seed)
    start = time.perf_counter()
    rows = [_row(t, per_target, rng) for t in all_targets]
    total = [sum(r[i] for r in rows) for i in (1, 2, 3, 4)]
    rows.append(["total", *total, f"{max(float(r[5]) for r in rows):.1f}", "", "", ""])
    head = ["target", "cases", "accepted", "rejected", "crashes", "slowest (ms)", "µs/case", "valid µs/case", "ratio"]
    table = "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head),
                        *("| " + " | ".join(str(c) for c in row) + " |" for row in rows)])
    summary = f"{total[0]} cases in {time.perf_counter() - start:.0f} s, seed {args.seed}; crashes {total[3]}"
    if args.out:
        Path(args.out).write_text(table + "\n\n" + summary + "\n")
    if args.markdown:
        print(table)
    else:
        widths = [max(len(str(x)) for x in col) for col in zip(head, *rows, strict=True)]
        for row in [head, *rows]:
            print("  ".join(str(c).rjust(w) for c, w in zip(row, widths, strict=True)))
    print("\n" + summary)
    return 1 if total[3] else 0


if __name__ == "__main__":
    sys.exit(main())
