"""`nudgebot view [SCENARIO]`: the browser view — push the robot with the mouse.

Without a scenario it runs the cooking task with the embedded model and its
simulated person, who corrects the robot toward each step; the mouse can push
the robot at any time.

Serves the page on 127.0.0.1 unless ``--host ADDR`` says otherwise (then with a
warning: whoever can reach that address can open the page and move the robot),
prints the URL, opens a browser unless ``--no-browser``, and runs until Ctrl-C.
Only the page it served can command it (:mod:`nudgebot.viewer.guard`).
"""

from __future__ import annotations

import argparse
import sys

from nudgebot.commands.ask_flags import add_ask_flags, ask_config, with_ask
from nudgebot.errors import NudgebotError
from nudgebot.planner.backends import BACKEND_NAMES
from nudgebot.planner.planner import MEMORY_MODES
from nudgebot.viewer.guard import LOOPBACK, exposure_warning  # stdlib only: `nudgebot --help` stays fast

DEFAULT_RUN = "the cooking task with the embedded model and its simulated person"
DEFAULT_PORT = 8765


def _view(args: argparse.Namespace) -> int:
    # heavy imports (MuJoCo, numpy) only when the command runs, so `nudgebot --help` stays fast
    from nudgebot.real.run import parse_robot
    from nudgebot.scenario import resolve_scenario
    from nudgebot.sim.build import build_session
    from nudgebot.viewer.runner import SimRunner
    from nudgebot.viewer.server import ViewerServer

    kind, host = parse_robot(args.robot)
    recording = None
    if args.record is not None:
        if kind != "sim":
            raise NudgebotError("--record: recordings are of the simulated arm for now (the cost of logging on a "
                                "real arm's 1 kHz control thread has not been measured)")
        from nudgebot.record.arm_model import iiwa_model
        from nudgebot.record.rerun_log import Recording

        recording = Recording(args.record, iiwa_model())   # a missing extra: one line, before anything runs
    if kind == "franka":
        from nudgebot.real.calibration import franka_config
        from nudgebot.robot.franka.arm import FrankaRobot
        from nudgebot.robot.franka.reach import fr3_reachable, why_fr3_unreachable
        from nudgebot.viewer.arm_runner import ArmRunner

        if args.scenario is None:
            raise NudgebotError("nudgebot view --robot franka:HOST needs a scenario file: its objects are poses in "
                                "the arm's base frame (docs/real-arms.md)")
        from nudgebot.task.reach_check import loading_for

        with loading_for("fr3"):  # its objects checked against the FR3's reach, not the simulated iiwa's
            scenario = with_ask(resolve_scenario(args.scenario), ask_config(args))
        config, uncalibrated = franka_config(args.calibration)
        runner = ArmRunner(scenario, FrankaRobot(host, config), reachable=fr3_reachable, why_unreachable=why_fr3_unreachable,
                           arm_name="FR3", backend=args.backend, memory=args.memory, seed=args.seed)
    else:
        uncalibrated = None
        if args.calibration is not None:
            raise NudgebotError("--calibration applies to a real arm (--robot franka:HOST)")
        if args.scenario is None:
            from nudgebot.sim.task_person import cooking_scenario, cooking_session

            scenario, build = cooking_scenario(), cooking_session
        else:
            scenario, build = resolve_scenario(args.scenario), build_session
        scenario = with_ask(scenario, ask_config(args))
        runner = SimRunner(scenario, backend=args.backend, memory=args.memory, seed=args.seed, build=build,
                           recording=recording)
    # bind first: a taken port or a bad --host fails before the sim is built
    server = ViewerServer(runner, port=args.port, host=args.host)
    try:
        warning = exposure_warning(server.address)
        if warning is not None:
            print(f"nudgebot view: warning: {warning}", file=sys.stderr, flush=True)
        runner.start()
        if uncalibrated:  # once connected: a refused connection stays one line
            print(f"nudgebot view: {uncalibrated}", file=sys.stderr, flush=True)
        print(f"nudgebot view: {scenario.name} with the {args.backend or scenario.planner.backend} planner "
              f"at {server.url}  (Ctrl-C to stop)", flush=True)
        if not args.no_browser:
            import webbrowser

            if not webbrowser.open(server.url):
                print("nudgebot view: no browser found; open the URL above", file=sys.stderr)
        try:
            server.serve_forever()
        except KeyboardInterrupt:
            print("\nnudgebot view: stopped", file=sys.stderr)
    finally:
        server.close()
        runner.stop()
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "view", help="browser view: push the robot with the mouse, see the belief and the LLM",
        description="Run a scenario in real time and serve a page (on 127.0.0.1 unless --host) showing the arm from "
                    "above and from the side, the belief particles, confidence, gains and the planner's "
                    "prompts and replies. Drag the end effector with the mouse to correct the robot.")
    parser.add_argument("scenario", nargs="?", default=None,
                        help=f"a scenario .toml file or a built-in name such as push_to_stove (default: {DEFAULT_RUN})")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT,
                        help=f"TCP port (default: {DEFAULT_PORT}; 0 = any free port)")
    parser.add_argument("--host", default=LOOPBACK, metavar="ADDR",
                        help=f"IPv4 address to listen on (default: {LOOPBACK}, this machine only); another "
                             "interface lets anyone who can reach it move the robot, so it prints a warning")
    parser.add_argument("--robot", default="sim", metavar="sim|franka:HOST",
                        help="the simulated iiwa (default), or attach to a Franka FR3 at HOST: the person pushes "
                             "the arm itself, the page shows belief, confidence, planner and history live")
    parser.add_argument("--backend", choices=BACKEND_NAMES, default=None,
                        help="planner backend (default: the scenario's); switchable on the page")
    parser.add_argument("--memory", choices=MEMORY_MODES, default=None,
                        help="correction memory mode (default: the scenario's)")
    parser.add_argument("--seed", type=int, default=None, help="random seed (default: the scenario's)")
    add_ask_flags(parser)
    parser.add_argument("--calibration", default=None, metavar="FILE",
                        help="with --robot franka:HOST: the arm's joint friction, from nudgebot calibrate")
    parser.add_argument("--record", default=None, metavar="FILE.rrd",
                        help="also record what the view shows for Rerun (needs the rerun extra): rerun FILE.rrd")
    parser.add_argument("--no-browser", action="store_true", help="only print the URL")
    parser.set_defaults(func=_view)
