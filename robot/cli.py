"""The `teachpad robot ...` subcommands of robot/. `register` returns the robot sub-subparsers so the app
can add the commands that need both the tablet game and the robot (`robot reach`)."""
from __future__ import annotations

import argparse
import json
import math


def register(sub):
    """Add `robot` and its own subcommands to the `teachpad` parser; returns the robot subparsers."""
    robot = sub.add_parser("robot", help="Darwin's body: kinematics and reach")
    rsub = robot.add_subparsers(dest="robot_command", metavar="ROBOT", required=True)
    p = rsub.add_parser("fk", help="hand-tip position (torso frame, metres) for three arm joint angles")
    p.add_argument("--arm", choices=("right", "left"), required=True)
    p.add_argument("--q", nargs=3, type=float, required=True, metavar=("SHOULDER_PITCH", "SHOULDER_ROLL", "ELBOW"),
                   help="servo angles in radians")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run_fk)
    return rsub


def run_fk(args: argparse.Namespace) -> int:
    from robot.model import ARM_JOINTS, DarwinModel

    if not all(math.isfinite(v) for v in args.q):
        print(f"teachpad robot fk: --q must be finite numbers, got {args.q}")
        return 2
    model = DarwinModel()
    joints = dict(zip(ARM_JOINTS[args.arm], args.q))
    outside = model.limit_violations(joints)
    xyz = model.fk(args.arm, args.q)
    if args.json:
        print(json.dumps({"arm": args.arm, "q": joints, "hand_tip": [float(v) for v in xyz],
                          "frame": "torso", "unit": "m", "outside_limits": outside}))
    else:
        print(f"{args.arm} hand tip (torso frame): x={xyz[0]:+.4f} y={xyz[1]:+.4f} z={xyz[2]:+.4f} m")
        for o in outside:
            print(f"  warning: {o} (outside the real-robot limits)")
    return 0
