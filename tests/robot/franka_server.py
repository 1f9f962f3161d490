"""A simulated Franka FR3 (franky-sim's MuJoCo simulator) behind the libfranka protocol, for the tests.

    python franka_server.py --host 127.0.0.21 [--push FX FY FZ --onset S --duration S] [--no-joint-friction]
                            [--guide-to X Y Z --force N --onset S] [--payload KG]

Serves one FR3 (and its Franka Hand) on ``--host`` (a loopback address; libfranka's port 1337).
``--push`` is a scripted person: a force (3,) N, world axes, on the hand body (``robot0_hand``,
through ``data.xfrc_applied``, at the body's centre of mass) from ``--onset`` s to ``--onset`` +
``--duration`` s, counted from the moment a client starts a motion (its first control command),
so the push lands at the same point of a test however long connecting took.

``--guide-to`` is a person who leads the hand to a point instead: from ``--onset`` s a spring-damper
force toward the point (3,) m, world, for the end effector (the hand's TCP, 0.1034 m along its z
axis), bounded by ``--force`` N, released over 0.2 s once the hand has stayed within 2 cm of it,
slowly, for 0.3 s.

``--payload KG`` hangs a mass from the hand: its weight (0, 0, −KG · 9.81) N at the TCP, from the start.

``--no-joint-friction`` zeroes MuJoCo's Coulomb friction (``dof_frictionloss``) at the seven arm
joints. franky-sim reports as ``tau_J`` the torque it applies (command plus gravity), not a
measurement: with friction on, the part of a push that the joints' friction holds is in no
reported torque. A real FR3's torque sensors sit on the link side of the gears, where the gear
friction does not reach, so the frictionless simulation is the one whose ``tau_J`` reads as the
sensors would.

Prints ``listening on HOST`` once the socket is bound, ``motion running`` once a client's motion has
run for 100 physics steps (0.1 s: its control loop is cycling), and exits with code 0 on SIGTERM.
It runs in its own process: libfranka's connect blocks without releasing the GIL, so a server in
the client's process would never answer.
"""

from __future__ import annotations

import argparse
import signal
import sys

HAND_BODY = "robot0_hand"
ARM_JOINTS = [f"robot0_fr3_joint{i}" for i in range(1, 8)]


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", required=True, help="loopback address to serve on, e.g. 127.0.0.21")
    parser.add_argument("--push", type=float, nargs=3, metavar=("FX", "FY", "FZ"), default=None,
                        help="force N, world axes, on the hand")
    parser.add_argument("--onset", type=float, default=1.0, help="s after the first motion starts")
    parser.add_argument("--duration", type=float, default=1.0, help="s")
    parser.add_argument("--no-joint-friction", action="store_true", help="zero the arm joints' frictionloss")
    parser.add_argument("--guide-to", type=float, nargs=3, metavar=("X", "Y", "Z"), default=None,
                        help="lead the end effector to this point, m world")
    parser.add_argument("--force", type=float, default=15.0, help="the guide's largest force, N")
    parser.add_argument("--payload", type=float, default=0.0, help="a mass hung from the hand, kg")
    return parser.parse_args(argv)


class _MotionAnnouncer:
    """Pre-step callback: prints ``motion running`` once, after ``steps`` physics steps of a motion."""

    def __init__(self, robot_server, steps: int = 100) -> None:
        self._server = robot_server
        self._left = steps

    def __call__(self, sim) -> None:
        if self._left > 0 and self._server.current_motion_id != 0:
            self._left -= 1
            if self._left == 0:
                print("motion running", flush=True)


class _ScriptedPush:
    """Pre-step callback: the push force on the hand body while the script says so."""

    def __init__(self, robot_server, hand_body: int, force_n: tuple[float, float, float], onset_s: float,
                 duration_s: float) -> None:
        self._server = robot_server
        self._body = hand_body
        self._force = force_n
        self._window = (onset_s, onset_s + duration_s)
        self._steps = -1  # physics steps since the first motion started; -1: none yet

    def __call__(self, sim) -> None:
        if self._steps < 0:
            if self._server.current_motion_id == 0:
                return
            self._steps = 0
        t_s = 1e-3 * self._steps  # franky-sim steps at 1 ms
        self._steps += 1
        if self._window[0] <= t_s < self._window[1]:
            sim.data.xfrc_applied[self._body, :3] += self._force


class _Guide:
    """Pre-step callback: a person leading the hand's TCP to a point, then letting go."""

    STIFFNESS_N_M, DAMPING_N_S_M, TCP_M = 150.0, 40.0, 0.1034
    ARRIVED_M, SLOW_M_S, HOLD_S, RELEASE_S = 0.02, 0.03, 0.3, 0.2

    def __init__(self, robot_server, hand_body: int, target_m, force_n: float, onset_s: float) -> None:
        import numpy as np

        self._np = np
        self._server, self._body = robot_server, hand_body
        self._target, self._limit, self._onset = np.array(target_m, dtype=float), force_n, onset_s
        self._steps = -1
        self._arrived_at = self._released_at = None
        self._previous = None  # (3,) m, the TCP one step before

    def __call__(self, sim) -> None:
        np = self._np
        if self._steps < 0:
            if self._server.current_motion_id == 0:
                return
            self._steps = 0
        t_s = 1e-3 * self._steps
        self._steps += 1
        data = sim.data
        tcp = data.xpos[self._body] + self.TCP_M * data.xmat[self._body].reshape(3, 3)[:, 2]  # (3,) m world
        velocity = np.zeros(3) if self._previous is None else (tcp - self._previous) / 1e-3
        self._previous = tcp.copy()
        force = np.zeros(3)
        if t_s >= self._onset and (self._released_at is None or t_s < self._released_at + self.RELEASE_S):
            offset = self._target - tcp
            close = np.linalg.norm(offset) < self.ARRIVED_M and np.linalg.norm(velocity) < self.SLOW_M_S
            if self._released_at is None:
                self._arrived_at = (self._arrived_at if self._arrived_at is not None else t_s) if close else None
                if self._arrived_at is not None and t_s - self._arrived_at >= self.HOLD_S:
                    self._released_at = t_s
            force = self.STIFFNESS_N_M * offset - self.DAMPING_N_S_M * velocity
            size = np.linalg.norm(force)
            if size > self._limit:
                force *= self._limit / size
            if self._released_at is not None:
                force *= max(0.0, 1.0 - (t_s - self._released_at) / self.RELEASE_S)
        data.xfrc_applied[self._body, :3] += force


class _ClearForces:
    """Pre-step callback, first of all: no force on the hand until the others add theirs this step."""

    def __init__(self, hand_body: int) -> None:
        self._body = hand_body

    def __call__(self, sim) -> None:
        sim.data.xfrc_applied[self._body] = 0.0


class _Payload:
    """Pre-step callback: a mass's weight at the hand's TCP (as a force at the body's CoM plus its moment)."""

    def __init__(self, hand_body: int, mass_kg: float) -> None:
        import numpy as np

        self._np, self._body = np, hand_body
        self._weight = np.array([0.0, 0.0, -9.81 * mass_kg])

    def __call__(self, sim) -> None:
        data = sim.data
        tcp = data.xpos[self._body] + _Guide.TCP_M * data.xmat[self._body].reshape(3, 3)[:, 2]
        data.xfrc_applied[self._body, :3] += self._weight
        data.xfrc_applied[self._body, 3:] += self._np.cross(tcp - data.xipos[self._body], self._weight)


def main(argv: list[str]) -> int:
    args = _parse(argv)
    import mujoco
    from franky_sim import SimulationServer
    from franky_sim.mujoco_simulator import MujocoSimulator

    with MujocoSimulator() as sim:
        sim.add_robot()
        with SimulationServer(sim, hostname_candidates=[args.host]) as server:
            if args.no_joint_friction:
                for name in ARM_JOINTS:
                    joint = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_JOINT, name)
                    sim.model.dof_frictionloss[sim.model.jnt_dofadr[joint]] = 0.0
            body = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, HAND_BODY)
            if body < 0:
                print(f"no body named {HAND_BODY!r} in franky-sim's model", file=sys.stderr)
                return 2
            sim.register_pre_step_callback(_ClearForces(body))
            sim.register_pre_step_callback(_MotionAnnouncer(server.robot_servers[0]))
            if args.push is not None:
                sim.register_pre_step_callback(
                    _ScriptedPush(server.robot_servers[0], body, tuple(args.push), args.onset, args.duration))
            if args.guide_to is not None:
                sim.register_pre_step_callback(
                    _Guide(server.robot_servers[0], body, args.guide_to, args.force, args.onset))
            if args.payload:
                sim.register_pre_step_callback(_Payload(body, args.payload))

            def stop(signum, frame) -> None:
                server.running = False  # the loop ends after this tick; the with blocks close the sockets

            signal.signal(signal.SIGTERM, stop)
            print(f"listening on {args.host}", flush=True)
            server.run_forever()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
