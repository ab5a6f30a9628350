"""`teachpad level ...` and `teachpad shoot ...`."""
from __future__ import annotations

import json
import math
import sys
import time

from web_tablet.game import Game, LaunchError, check_launch
from web_tablet.level import Level, LevelError, load_level
from web_tablet.variants import ATTEMPTS, SHIFT, Options, VariantError, manifest_path, variant_path, write_variants


def register(sub) -> None:
    """Add the tablet's subcommands to the `teachpad` parser."""
    level = sub.add_parser("level", help="inspect Science Birds level files")
    level_sub = level.add_subparsers(dest="level_command", metavar="ACTION")
    info = level_sub.add_parser("info", help="what a level file contains and what was repaired reading it")
    info.add_argument("file", metavar="FILE")
    info.add_argument("--json", action="store_true", help="print JSON")
    info.set_defaults(func=cmd_level_info)
    variants = level_sub.add_parser(
        "variants", help="write playable variants of a level: pigs and whole structures moved, settled, checked")
    variants.add_argument("file", metavar="LEVEL")
    variants.add_argument("--n", type=int, required=True, help="how many variants (numbered from 1)")
    variants.add_argument("--seed", type=int, default=0, help="seed of the variants (default 0)")
    variants.add_argument("--out", required=True, metavar="DIR",
                          help="write DIR/vNN/<level>.xml and DIR/<level>.variants.json")
    variants.add_argument("--shift", type=float, default=SHIFT, metavar="UNITS",
                          help=f"most units a structure or pig moves sideways (default {SHIFT:g})")
    variants.add_argument("--mirror", action="store_true", help="mirror the spacing of the structures")
    variants.add_argument("--raise-platforms", type=float, default=0.0, metavar="UNITS",
                          help="raise each platform clear of the ground, with what stands on it, by up to UNITS")
    variants.add_argument("--attempts", type=int, default=ATTEMPTS, help="candidates drawn per variant")
    variants.add_argument("--json", action="store_true", help="print the manifest as JSON")
    variants.set_defaults(func=cmd_level_variants)
    level.set_defaults(func=lambda args: (level.print_help(), 0)[1])

    shoot = sub.add_parser("shoot", help="one shot from a level's start, simulated to rest")
    shoot.add_argument("file", metavar="FILE")
    shoot.add_argument("--angle", type=float, required=True, help="degrees above horizontal, in (-90, 90]")
    shoot.add_argument("--power", type=float, required=True, help="pull fraction in [0, 1]")
    shoot.add_argument("--tap", type=float, default=None, metavar="SECONDS",
                       help="use the bird's power this many seconds after launch")
    shoot.add_argument("--png", metavar="OUT", help="write the final screen as PNG")
    shoot.add_argument("--json", action="store_true", help="print JSON")
    shoot.set_defaults(func=cmd_shoot)


def _fail(message: str) -> int:
    print(f"teachpad: {message}", file=sys.stderr)
    return 2


def level_summary(level: Level) -> dict:
    pigs: dict[str, int] = {}
    for p in level.pigs:
        pigs[p.type] = pigs.get(p.type, 0) + 1
    return {
        "name": level.name, "path": level.path, "schema": level.schema, "width": level.width,
        "world_width": level.width * 17.5,
        "camera": {"x": level.camera.x, "y": level.camera.y, "min_width": level.camera.min_width,
                   "max_width": level.camera.max_width},
        "birds": list(level.birds),
        "slingshot": {"x": level.slingshot.x, "y": level.slingshot.y},
        "pigs": len(level.pigs), "pigs_by_type": pigs,
        "blocks": len(level.blocks), "blocks_by_material": level.blocks_by_material(),
        "tnt": len(level.tnts), "platforms": len(level.platforms),
        "repairs": list(level.repairs), "warnings": list(level.warnings),
    }


def cmd_level_info(args) -> int:
    try:
        level = load_level(args.file)
    except LevelError as e:
        return _fail(str(e))
    s = level_summary(level)
    if args.json:
        print(json.dumps(s, indent=2))
        return 0
    print(f"level      {s['name']}  ({s['path']}; {s['schema']} schema)")
    print(f"width      {s['width']} tile(s) = {s['world_width']:g} units")
    print(f"camera     x={level.camera.x:g} y={level.camera.y:g} width {level.camera.min_width:g}..{level.camera.max_width:g}")
    print(f"birds      {len(level.birds)}: {', '.join(level.birds)}")
    print(f"slingshot  x={level.slingshot.x:g} y={level.slingshot.y:g}")
    print(f"pigs       {s['pigs']}" + (f" ({', '.join(f'{k} {v}' for k, v in s['pigs_by_type'].items())})" if s['pigs'] else ""))
    print(f"blocks     {s['blocks']} ({', '.join(f'{k} {v}' for k, v in s['blocks_by_material'].items())})")
    print(f"TNT        {s['tnt']}")
    print(f"platforms  {s['platforms']}")
    for title, items in (("repairs", s["repairs"]), ("warnings", s["warnings"])):
        print(f"{title:<10} {len(items) or 'none'}")
        for item in items:
            print(f"  - {item}")
    return 0


def cmd_level_variants(args) -> int:
    """Exit 0 when every variant was made, 1 when one could not be (each says why), 2 on bad input."""
    try:
        if not 1 <= args.n <= 1000:
            raise ValueError(f"--n {args.n} must be in 1..1000")
        opts = Options(shift=args.shift, mirror=args.mirror, raise_platforms=args.raise_platforms,
                       attempts=args.attempts)
        variants = write_variants(args.file, args.n, args.out, seed=args.seed, opts=opts)
    except (LevelError, ValueError) as e:
        if isinstance(e, VariantError):
            print(f"{args.file}: no variants: {e}", file=sys.stderr)
            return 1
        return _fail(str(e))
    except OSError as e:
        return _fail(f"--out {args.out}: cannot write: {e.strerror or e}")
    made = [v for v in variants if v.level is not None]
    if args.json:
        print(json.dumps(json.loads(manifest_path(args.out, load_level(args.file)).read_text()), indent=1))
    else:
        for v in variants:
            if v.level is None:
                print(f"v{v.index:02d}: not made: {v.reason}")
            else:
                print(f"v{v.index:02d}: {variant_path(args.out, v.index, v.level)} ({'; '.join(v.moves)})")
    if len(made) < len(variants):
        print(f"{args.file}: {len(variants) - len(made)} of {len(variants)} variants could not be made",
              file=sys.stderr)
        return 1
    return 0


def cmd_shoot(args) -> int:
    try:
        check_launch(args.angle, args.power)
        if args.tap is not None and not (math.isfinite(args.tap) and args.tap >= 0):
            raise LaunchError(f"tap {args.tap!r} must be a number of seconds >= 0")
    except LaunchError as e:
        return _fail(f"shoot: {e}")
    try:
        level = load_level(args.file)
    except LevelError as e:
        return _fail(str(e))
    t0 = time.perf_counter()
    game = Game(level)
    outcome = game.launch(args.angle, args.power, tap_at=args.tap)
    wall = time.perf_counter() - t0
    if args.png:
        from web_tablet.render import render_png
        try:
            render_png(game, args.png)
        except OSError as e:
            return _fail(f"--png {args.png}: cannot write: {e.strerror or e}")
    result = {"level": level.name, "angle": args.angle, "power": args.power, "bird": outcome.bird,
              "score": outcome.score, "score_gained": outcome.score_gained, "pigs_killed": outcome.pigs_killed,
              "blocks_destroyed": outcome.blocks_destroyed, "won": outcome.won, "lost": outcome.lost,
              "birds_left": outcome.birds_left, "sim_seconds": outcome.sim_seconds,
              "wall_seconds": round(wall, 4)}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        state = "won" if outcome.won else "lost" if outcome.lost else "going on"
        print(f"{level.name}: {outcome.bird} at {args.angle:g} deg, power {args.power:g}")
        print(f"score {outcome.score} (+{outcome.score_gained}), pigs killed {outcome.pigs_killed}, "
              f"blocks destroyed {outcome.blocks_destroyed}, level {state}, birds left {outcome.birds_left}")
        print(f"simulated {outcome.sim_seconds:.2f} s in {wall:.3f} s wall "
              f"({outcome.sim_seconds / max(wall, 1e-9):.0f}x real time)")
    return 0
