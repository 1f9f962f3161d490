"""`nudgebot view`: a person drags the robot on the page and the session detects the correction."""

from __future__ import annotations

import json
import socket
import threading
import time
import urllib.request
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np
import pytest
from viewer_browser import chromium
from viewer_http import request
from viewer_wait import event_log, event_types, wait_for

from nudgebot import cli
from nudgebot.errors import NudgebotError
from nudgebot.task.scene import kitchen
from nudgebot.viewer import drag as drag_module
from nudgebot.viewer.drag import DragConfig, DragState, drag_force, parse_target
from nudgebot.viewer.runner import SimRunner

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"
STOVE = kitchen()["on the stove"].position[:2]  # m, world x–y, where the built-in kitchen has it


# -- the mouse as a spring ---------------------------------------------------------------------------------------
def test_drag_force_pulls_toward_the_target_and_is_bounded():
    config = DragConfig()
    ee, still = np.array([0.5, 0.0, 0.3]), np.zeros(3)
    near = drag_force(ee + [0.0, 0.1, 0.0], ee, still, config)
    np.testing.assert_allclose(near, [0.0, 15.0, 0.0])                 # k = 150 N/m
    far = drag_force(ee + [0.0, 5.0, 0.0], ee, still, config)
    assert np.linalg.norm(far) == pytest.approx(config.max_force_n)   # at most 30 N
    assert far[1] > 0
    damped = drag_force(ee, ee, np.array([0.1, 0.0, 0.0]), config)
    assert damped[0] < 0                                              # a hand resists motion


def test_drag_target_is_validated_and_clipped():
    with pytest.raises(NudgebotError, match=r"\[x, y, z\]"):
        parse_target([0.1, "a", 0.2])
    with pytest.raises(NudgebotError):
        parse_target([0.1, float("nan"), 0.2])
    assert parse_target([9.0, 0.0, 0.3])[0] == drag_module.WORKSPACE_MAX[0]


def test_a_drag_not_renewed_lapses(monkeypatch):
    now = [100.0]
    monkeypatch.setattr(drag_module.time, "monotonic", lambda: now[0])
    state = DragState(DragConfig(lease_s=1.0))
    state.set([0.4, 0.1, 0.3])
    assert state.target() is not None
    now[0] += 1.5                      # the page went away without /release
    assert state.target() is None


# -- the server -------------------------------------------------------------------------------------------------------
def test_endpoints_validate_and_answer_json(viewer):
    runner, server = viewer
    status, reply = request(server, "/drag", {"target": [0.4, "x", 0.3]})
    assert status == 400 and "[x, y, z]" in reply["error"]
    status, reply = request(server, "/drag", {})
    assert status == 400
    assert request(server, "/drag", {"target": [0.4, 0.1, 0.3]}) == (200, {"ok": True})
    assert runner.drag.target() is not None
    assert request(server, "/release", {}) == (200, {"ok": True})
    assert runner.drag.target() is None
    status, reply = request(server, "/backend", {"backend": "gpt"})
    assert status == 400 and "scripted" in reply["error"]
    status, reply = request(server, "/nowhere")
    assert status == 404
    with urllib.request.urlopen(server.url, timeout=5) as page:
        html = page.read().decode()
    assert 'id="scene"' in html
    for asset in ("/style.css", "/app.js", "/vendor/three.module.min.js"):   # everything local: works offline
        assert f'"{asset}"' in html
    for asset in ("/style.css", "/app.js", "/scene3d.js", "/vendor/three.module.min.js", "/vendor/three.core.min.js",
                  "/vendor/OrbitControls.js"):
        with urllib.request.urlopen(server.url.rstrip("/") + asset, timeout=5) as response:
            assert response.status == 200 and response.read()
    assert "http" not in html.replace(server.url, "")


def test_state_stream_sends_snapshots_and_events(viewer):
    _, server = viewer
    with urllib.request.urlopen(server.url + "state", timeout=5) as stream:
        assert stream.headers["Content-Type"] == "text/event-stream"
        messages = []
        for raw in stream:
            line = raw.decode()
            if line.startswith("data: "):
                messages.append(json.loads(line[6:]))
                if any(e["type"] == "action_started" for m in messages for e in m["events"]):
                    break
    snapshot = messages[-1]["state"]["snapshot"]
    assert {"ee_position", "link_positions", "particles", "mass", "objects"} <= snapshot.keys()
    assert messages[-1]["state"]["viewer"]["backend"] == "scripted"


def test_backend_switch_rebuilds_the_session(viewer):
    runner, server = viewer
    wait_for(lambda: "action_started" in event_types(runner), what="the first action")
    assert request(server, "/backend", {"backend": "scripted"}) == (200, {"ok": True})
    wait_for(lambda: "backend_switched" in event_types(runner), what="the switch")
    events = runner.events_since(0)
    assert {e["session"] for e in events} >= {1, 2}
    wait_for(lambda: any(e["type"] == "action_started" and e["session"] == 2 for e in runner.events_since(0)),
             what="the rebuilt session to start its action")


def test_a_failed_switch_is_reported_and_the_old_session_runs_on(carry_pot):
    from nudgebot.sim.build import build_session

    def build(scenario, events, backend_name=None, **options):
        if backend_name == "local":
            raise NudgebotError("model file not found: /nowhere.gguf")
        return build_session(scenario, events, backend_name=backend_name, **options)

    runner = SimRunner(carry_pot, build=build)
    runner.start()
    try:
        runner.switch_backend("local")
        error = wait_for(lambda: [e for e in runner.events_since(0) if e["type"] == "viewer_error"],
                         what="the switch to fail")[0]
        assert error["message"] == "could not switch to the local backend: model file not found: /nowhere.gguf"
        seen, _ = runner.wait_state(0, 5.0)
        _, state = runner.wait_state(seen, 5.0)  # a state published after the error was seen
        assert state["viewer"]["backend"] == "scripted" and state["viewer"]["switching"] is None
        t0 = state["snapshot"]["t"]
        wait_for(lambda: runner.wait_state(0, 1.0)[1]["snapshot"]["t"] > t0, what="the old session to run on")
    finally:
        runner.stop()


def test_a_taken_port_is_a_one_line_error(monkeypatch, capsys):
    if "nudgebot.commands.view" not in cli.COMMAND_MODULES:   # until the lead registers the command
        monkeypatch.setattr(cli, "COMMAND_MODULES", cli.COMMAND_MODULES + ("nudgebot.commands.view",))
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        code = cli.main(["view", "--port", str(port), "--no-browser"])
    err = capsys.readouterr().err
    assert code == 2
    assert err == f"nudgebot: error: port {port} is already in use on 127.0.0.1; pass --port N\n"


# -- the page, in a real browser ----------------------------------------------------------------------------------------
@contextmanager
def targets_seen(runner: SimRunner, every_s: float = 0.02) -> Iterator[list[np.ndarray]]:
    """The drag targets the server holds while the block runs, polled from another thread."""
    seen: list[np.ndarray] = []
    done = threading.Event()

    def poll() -> None:
        while not done.wait(every_s):
            target = runner.drag.target()
            if target is not None:
                seen.append(target)

    thread = threading.Thread(target=poll, daemon=True)
    thread.start()
    try:
        yield seen
    finally:
        done.set()
        thread.join(timeout=5.0)


def release_mouse(driver) -> None:
    from selenium.webdriver.common.actions.action_builder import ActionBuilder

    release = ActionBuilder(driver, duration=0)
    release.pointer_action.pointer_up()
    release.perform()


def drag_handle_toward(driver, runner: SimRunner, aim: list[float], targets: list, attempts: int = 5,
                       screen: tuple[dict, dict] | None = None) -> None:
    """Press on the moving end-effector handle and pull it to where world point ``aim`` (3,) m shows,
    over ~0.8 s, then hold it there ~0.8 s, mouse kept down.

    The handle moves while the gesture travels through WebDriver (slowly, on a loaded machine), so a
    press can land beside it, as a person's can, and turn the view instead; then the mouse is let go
    and the gesture repeated, aimed anew.
    Press and pull go in one action chain: chromedriver ends the pointer capture between chains, and with
    it the drag. ``targets``: the server's drag targets seen meanwhile (:func:`targets_seen`); ``screen``:
    (the handle, the aim) on screen (px) for the first press, if the caller has just read them.
    """
    from selenium.webdriver.common.actions.action_builder import ActionBuilder

    for attempt in range(attempts):
        if attempt or screen is None:
            screen = driver.execute_script("const n = window.nudgebot;"
                                           "return [n.eeScreenPosition(), n.worldToScreen(arguments[0])];", list(aim))
        start, goal = screen
        actions = ActionBuilder(driver, duration=0)
        mouse = actions.pointer_action
        mouse.move_to_location(round(start["x"]), round(start["y"]))
        mouse.pointer_down()
        steps = 16
        for i in range(1, steps + 1):
            a = i / steps
            mouse.move_to_location(round(start["x"] + a * (goal["x"] - start["x"])),
                                   round(start["y"] + a * (goal["y"] - start["y"])))
            mouse.pause(0.05)
        for i in range(8):   # then held over the goal, so a page slowed by a loaded machine sends it too
            mouse.move_to_location(round(goal["x"]) + i % 2, round(goal["y"]))
            mouse.pause(0.1)
        actions.perform()
        if targets:
            return
        release_mouse(driver)
    pytest.fail(f"the page took no drag in {attempts} presses on the handle\n{event_log(runner)}")


@pytest.mark.slow
def test_dragging_the_hand_to_the_stove_is_a_correction(idle_viewer):
    from selenium.webdriver.common.by import By

    runner, server = idle_viewer
    ARTIFACTS.mkdir(exist_ok=True)
    with chromium() as driver:
        driver.get(server.url)
        # start the sim once the page listens, so the drag surely begins while the pot is on its way
        wait_for(lambda: driver.execute_script("return !!(window.nudgebot && window.nudgebot.model())"),
                 what="the page's script and the arm's model")
        runner.start()
        # the carry seen at the server, then one round trip: the hand's height, the stove there and the
        # handle on screen (WebDriver is slow on a loaded machine, and the carry lasts 7 s)
        wait_for(lambda: "action_started" in event_types(runner), what="the carry to start")
        z, goal, start = wait_for(lambda: driver.execute_script(
            "const n = window.nudgebot, s = n && n.state();"
            "if (!s || !s.snapshot.action) return null;"
            "const z = s.snapshot.ee_position[2];"
            "return [z, n.worldToScreen([...arguments[0], z]), n.eeScreenPosition()];", list(STOVE)),
            what="the page to show the robot carrying the pot to the counter")
        ee_before = np.array(runner.wait_state(0, 5.0)[1]["snapshot"]["ee_position"])
        with targets_seen(runner) as targets:
            drag_handle_toward(driver, runner, [*STOVE, z], targets, screen=(start, goal))
        # the cursor over the stove's point at the hand's height pulled toward it: its ray met the
        # horizontal plane at the hand's height when it was pressed. The target keeps the grab's offset
        # (how far the hand moved between the test's read of it and the press), and a loaded page sends
        # the cursor's latest position late: most of the way, not to the centimetre
        closest = min(targets, key=lambda t: np.linalg.norm(t[:2] - STOVE))
        assert np.linalg.norm(closest[:2] - STOVE) < 0.5 * np.linalg.norm(ee_before[:2] - STOVE), (
            closest, ee_before, len(targets), targets[0], targets[-1], event_log(runner))
        same_plane = np.array([t for t in targets if abs(t[2] - closest[2]) < 1e-3])   # the press's plane
        assert np.ptp(same_plane[:, 0]) + np.ptp(same_plane[:, 1]) > 0.05   # the drag moved in x–y at one height
        assert 0.0 < closest[2] < z + 0.1          # the hand's height, not the cursor's depth

        # hold 0.6 s of sim time, let go (sim time, not wall time: on a loaded machine the paced
        # sim falls behind the clock)
        sim_time = lambda: driver.execute_script("return window.nudgebot.state().snapshot.t;")  # noqa: E731
        held_from = sim_time()
        wait_for(lambda: sim_time() - held_from >= 0.3, what="0.3 s of sim time with the hand held")
        driver.save_screenshot(str(ARTIFACTS / "viewer-drag.png"))   # mid-drag: the spring, the particles
        wait_for(lambda: sim_time() - held_from >= 0.6, what="0.6 s of sim time with the hand held")
        ee_held = np.array(runner.wait_state(0, 5.0)[1]["snapshot"]["ee_position"])
        release_mouse(driver)
        # the drag moved the arm toward the stove
        assert np.linalg.norm(ee_held[:2] - STOVE) < np.linalg.norm(ee_before[:2] - STOVE) - 0.02

        detected = wait_for(
            lambda: driver.find_elements(By.CSS_SELECTOR, "#history li[data-type='correction_detected']"),
            what="the page's history to show correction_detected", explain=lambda: event_log(runner))
        server_events = runner.events_since(0)
        types = [e["type"] for e in server_events]
        assert "drag_started" in types and "drag_ended" in types      # the page's pointer drag reached the sim
        corrections = [e for e in server_events if e["type"] == "correction_detected"]
        assert corrections and corrections[0]["from"] == "place 'on the counter'"
        assert "stove" in corrections[0]["to"], corrections[0]
        assert corrections[0]["peak_force_n"] > 2.0      # the drag's force, from the arm's estimate
        assert "stove" in detected[0].text
        time.sleep(0.5)  # let the panels settle for a readable screenshot (not an assertion)
        driver.save_screenshot(str(ARTIFACTS / "viewer.png"))
