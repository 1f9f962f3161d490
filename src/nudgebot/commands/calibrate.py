"""`nudgebot calibrate --robot franka:HOST --out FILE`: identify a real arm's joint friction."""

from __future__ import annotations

import argparse
import sys


def _calibrate(args: argparse.Namespace) -> int:
    from nudgebot.errors import NudgebotError
    from nudgebot.real.calibration import calibrate_friction, write_calibration
    from nudgebot.real.run import parse_robot

    kind, host = parse_robot(args.robot)
    if kind != "franka":
        raise NudgebotError("nudgebot calibrate: expected --robot franka:HOST (the simulated iiwa's friction is its "
                            "model's: nothing to identify)")
    from nudgebot.robot.franka.arm import FrankaRobot
    from nudgebot.robot.franka.config import FR3_JOINT_LOWER_RAD, FR3_JOINT_UPPER_RAD

    arm = FrankaRobot(host)
    arm.connect()
    print(f"nudgebot calibrate: the FR3 at {host} moves each joint ±{args.amplitude} rad about where it stands for "
          f"{args.duration:.0f} s; keep clear and do not touch it", file=sys.stderr, flush=True)
    try:
        fit = calibrate_friction(arm, args.duration, args.amplitude, (FR3_JOINT_LOWER_RAD, FR3_JOINT_UPPER_RAD),
                                 progress=lambda f: print(f"\r  {100 * f:3.0f} %", end="", file=sys.stderr,
                                                          flush=True))
    finally:
        print(file=sys.stderr)
        arm.disconnect()
    path = write_calibration(args.out, fit, f"FR3 at {host}")
    f = fit.friction
    print(f"Coulomb friction (N·m):  {list(f.coulomb_nm)}")
    print(f"viscous (N·m·s/rad):     {list(f.viscous_nms_rad)}")
    print(f"margin (N·m):            {list(f.margin_nm)}; spread {f.spread}")
    print(f"→ {path}; use it with --calibration {path}")
    return 0


def register(subparsers) -> None:
    parser = subparsers.add_parser("calibrate", help="identify a real arm's joint friction (a short free motion)")
    parser.add_argument("--robot", required=True, metavar="franka:HOST", help="the arm, e.g. franka:172.16.0.2")
    parser.add_argument("--out", required=True, help="the calibration file to write (TOML)")
    parser.add_argument("--duration", type=float, default=12.0, help="seconds of motion (default 12)")
    parser.add_argument("--amplitude", type=float, default=0.25, help="rad about the current pose (default 0.25)")
    parser.set_defaults(func=_calibrate)
