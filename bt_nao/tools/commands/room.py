"""``bt-nao room``: generate a random room file, or check that a room file loads and is valid."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bt_nao.errors import InputError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("room", help="generate or check room files", description=__doc__)
    sub = p.add_subparsers(dest="room_command", metavar="ACTION")
    gen = sub.add_parser("generate", help="write a random valid room in the project's JSON format")
    gen.add_argument("--seed", type=int, required=True, help="seed of the room (same seed, same room)")
    gen.add_argument("--out", required=True, help="the JSON file to write")
    gen.add_argument("--kind", choices=("rect", "L", "U", "multi"), default=None, help="room shape (default: drawn from the seed)")
    gen.add_argument("--min-box", type=float, default=0.3, help="minimum box side (m, default %(default)s)")
    gen.add_argument("--clearance", type=float, default=0.6, help="minimum gap between boxes and walls (m, default %(default)s)")
    gen.set_defaults(func=run_generate)
    chk = sub.add_parser("check", help="load and validate a room file (any format)")
    chk.add_argument("file", help="the room file")
    chk.add_argument("--resolution", type=float, default=0.02, help="metres per pixel for a PNG/PGM room (default %(default)s)")
    chk.add_argument("--clearance", type=float, default=0.6, help="minimum gap between boxes (m, default %(default)s)")
    chk.set_defaults(func=run_check)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def run_generate(args: argparse.Namespace) -> int:
    from dart_sim.generator import generate_room, save_room

    if args.min_box <= 0:
        raise InputError(f"--min-box {args.min_box}: must be positive")
    if args.clearance < 0:
        raise InputError(f"--clearance {args.clearance}: must be >= 0")
    out = Path(args.out)
    if not out.parent.is_dir():
        raise InputError(f"--out {out}: directory {out.parent} does not exist")
    room = generate_room(args.seed, args.kind, min_box=args.min_box, clearance=args.clearance)
    save_room(room, out)
    print(f"{out}: {room.name}, {len(room.outline)} vertices, {len(room.boxes)} boxes", file=sys.stderr)
    return 0


def run_check(args: argparse.Namespace) -> int:
    from dart_sim.ground_truth import GroundTruth
    from dart_sim.rooms import load_room

    room = load_room(args.file, resolution=args.resolution, clearance=args.clearance)
    start = room.start_poses(1)[0]
    gt = GroundTruth(room, resolution=0.02)
    print(
        f"{args.file}: ok: {room.name}, {len(room.outline)} outline vertices, {len(room.boxes)} boxes, "
        f"{len(room.obstacles())} solid pieces, free area {gt.free_area():.2f} m^2, "
        f"start ({start.x:.2f}, {start.y:.2f}, {start.theta:.2f})"
    )
    return 0
