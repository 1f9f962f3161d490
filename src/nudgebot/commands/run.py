"""`nudgebot run SCENARIO --out DIR`: one headless session, its events, summary and figures."""

from __future__ import annotations

import sys

from nudgebot.commands.ask_flags import add_ask_flags, ask_config, with_ask
from nudgebot.commands.exit_codes import NOTHING_DONE, OK


def _run(args) -> int:
    from nudgebot.headless import run_scenario
    from nudgebot.real.run import parse_robot
    from nudgebot.scenario import resolve_scenario
    from nudgebot.task.reach_check import loading_for

    with loading_for("fr3" if parse_robot(args.robot)[0] == "franka" else "iiwa"):  # the arm it runs on
        scenario = resolve_scenario(args.scenario)
    scenario = with_ask(scenario, ask_config(args))
    summary = run_scenario(scenario, args.out, seed=args.seed, plots=args.plots, duration_s=args.duration,
                           backend_name=args.backend, memory_mode=args.memory, robot=args.robot,
                           calibration=args.calibration, record=args.record)
    done = sum(a["outcome"] == "succeeded" for a in summary["actions"])
    print(f"{summary['scenario']}: {done}/{len(summary['actions'])} actions completed, "
          f"{len(summary['corrections'])} correction(s), {summary['sim_time_s']:.1f} s simulated in "
          f"{summary['wall_time_s']:.1f} s ({summary['real_time_factor']:.1f}× real time) → {args.out}")
    if summary["unreachable"]:
        print(f"  not offered, out of the arm's reach from its rest pose: {', '.join(summary['unreachable'])}")
    if "control" in summary:
        control = summary["control"]
        print(f"  {summary['robot']}: {summary['ended_because']}; {control['cycles']} control cycles, "
              f"{control['slow_cycles']} computed in over 0.5 ms, largest gap between states "
              f"{control['max_gap_s'] * 1e3:.1f} ms, {control['errors']} libfranka error(s)")
    for c in summary["corrections"]:
        print(f"  corrected {c['from']} → {c['to']}: detected {c['t_detected'] - c['t_push_start']:.2f} s after "
              f"the push began; peak {c['peak_force_n']:.1f} N, impulse {c['impulse_ns']:.2f} N·s")
    if summary["running_at_end"] is not None:
        print(f"  still running when the run ended: {summary['running_at_end']}")
    if not summary["actions"] and summary["running_at_end"] is None:
        why = summary.get("planner_problem") or "it was never asked"
        print(f"nudgebot: the planner never produced a usable action: {why}", file=sys.stderr)
        return NOTHING_DONE
    return OK


def register(subparsers) -> None:
    from nudgebot.planner.backends import BACKEND_NAMES

    parser = subparsers.add_parser("run", help="run a scenario headless: in the simulated kitchen, or on a real arm")
    parser.add_argument("scenario", help="a scenario TOML file, or a built-in name (e.g. push_to_stove)")
    parser.add_argument("--out", required=True, help="folder for events.jsonl, summary.json and figures")
    parser.add_argument("--seed", type=int, default=None, help="random seed (default: the scenario's)")
    parser.add_argument("--plots", action="store_true", help="also write PNG figures (paper Fig. 3 e–g)")
    parser.add_argument("--duration", type=float, default=None, help="sim seconds (default: the scenario's)")
    parser.add_argument("--backend", choices=sorted(BACKEND_NAMES), default=None,
                        help="planner backend (default: the scenario's)")
    parser.add_argument("--memory", choices=["off", "hint", "override"], default=None)
    parser.add_argument("--robot", default="sim", metavar="sim|franka:HOST",
                        help="the simulated iiwa (default), or a Franka FR3 at HOST through libfranka (torque "
                             "control at 1 kHz; the scenario's objects are poses in its base frame)")
    add_ask_flags(parser)
    parser.add_argument("--calibration", default=None, metavar="FILE",
                        help="a real arm's joint friction, from nudgebot calibrate (default: a prior, uncompensated)")
    parser.add_argument("--record", default=None, metavar="FILE.rrd",
                        help="also record the run for Rerun (the arm, belief, scalars and events over time; "
                             "needs the rerun extra); open it with: rerun FILE.rrd")
    parser.set_defaults(func=_run)
