"""The 3D view: the arm's geometry from its model, drawn in WebGL, and the run's data kept from other sites."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace

import numpy as np
import pytest
from test_viewer_security import REBOUND, other_site
from viewer_browser import chromium
from viewer_http import page_headers, request, send
from viewer_wait import event_log, wait_for

from nudgebot.record.arm_model import iiwa_model
from nudgebot.scenario import PlannerSettings
from nudgebot.sim.task_person import cooking_scenario, cooking_session
from nudgebot.viewer.runner import SimRunner
from nudgebot.viewer.server import ViewerServer

BACKGROUND = np.array([247, 248, 250])   # the scene's clear colour (0xf7f8fa)


def test_the_model_is_the_arms_mjcf_and_each_snapshot_poses_its_bodies(viewer):
    runner, server = viewer
    status, model = request(server, "/model")
    assert status == 200
    mjcf = iiwa_model()
    assert model["arm"] == "iiwa14" and model["bodies"] == list(mjcf.bodies)
    assert [(g["type"], g["body"]) for g in model["geoms"]] == [(g.type, g.body) for g in mjcf.geoms]
    assert {g["type"] for g in model["geoms"]} >= {"capsule", "cylinder", "plane"}
    assert model["ds_gain_pos"] > 0
    _, state = runner.wait_state(0, 5.0)
    snapshot = state["snapshot"]
    bodies = np.array(snapshot["bodies"])
    assert bodies.shape == (len(mjcf.bodies), 7)
    np.testing.assert_allclose(np.linalg.norm(bodies[:, 3:], axis=1), 1.0, atol=1e-3)   # unit quaternions
    # the arm's links where the simulated robot has them (its own MuJoCo data), within the rounding
    np.testing.assert_allclose(bodies[1:, :3], np.array(snapshot["link_positions"]), atol=2e-4)


def test_reads_of_the_runs_data_from_other_sites_are_refused(viewer):
    _, server = viewer
    own = {"Origin": server.url.rstrip("/"), "Sec-Fetch-Site": "same-origin"}
    foreign = {
        # what Chromium sends for another site's EventSource, fetch or script tag
        "foreign Origin": {"Origin": "http://evil.example"},
        "cross-site fetch": {"Sec-Fetch-Site": "cross-site"},
        "same-site, another port": {"Origin": f"http://127.0.0.1:{server.port + 1}", "Sec-Fetch-Site": "same-site"},
        "rebinding Host": {**own, "Host": f"{REBOUND}:{server.port}"},
    }
    for path in ("/model", "/events", "/state"):
        for what, headers in foreign.items():
            status, response_headers, reply = send(server, "GET", path, headers)
            assert status == 403, (path, what, status)
            assert response_headers["Content-Type"] == "application/json"
            assert json.loads(reply)["error"], (path, what)
    for path in ("/model", "/events"):   # the page's own reads are served
        assert send(server, "GET", path, own)[0] == 200
    # the page itself still opens from a link elsewhere (it carries no data until its own script asks)
    assert send(server, "GET", "/", {"Sec-Fetch-Site": "cross-site"})[0] == 200
    assert page_headers(server)   # and its token is in it


@contextmanager
def running_page(runner: SimRunner) -> Iterator:
    """``runner`` served and started, its page open in headless Chromium (the driver); all stopped after."""
    server = ViewerServer(runner, port=0)
    server.start()
    runner.start()
    try:
        with chromium() as driver:
            driver.get(server.url)
            yield driver
    finally:
        server.close()
        runner.stop()


def pixel(driver, point) -> np.ndarray:
    return np.array(driver.execute_script("return window.nudgebot.pixelAt(arguments[0]);", point)[:3])


@pytest.mark.slow
def test_the_default_scene_renders_the_arm_and_the_objects_in_webgl():
    # the default view's cooking kitchen and person, with a script in place of the embedded model
    scripted = replace(cooking_scenario(), planner=PlannerSettings(backend="scripted",
                                                                  replies=("# Pick ; cooking pot &",)))
    runner = SimRunner(scripted, build=cooking_session)
    with running_page(runner) as driver:
        info = wait_for(lambda: driver.execute_script(
            "const n = window.nudgebot; return n && n.model() && n.state() && n.scene().objects ? n.scene() : null;"),
            what="the page to draw the model and the objects", explain=lambda: event_log(runner))
        assert info["webgl2"] is True
        assert info["armMeshes"] == len(iiwa_model().geoms) and info["bodies"] == len(iiwa_model().bodies)
        assert info["objects"] == len(scripted.scene.objects)
        wait_for(lambda: driver.execute_script("return window.nudgebot.scene().frames;") > 1, what="frames drawn")
        info = driver.execute_script("return window.nudgebot.scene();")
        assert info["calls"] > info["armMeshes"] and info["triangles"] > 1000
        snapshot = driver.execute_script("return window.nudgebot.state().snapshot;")
        elbow = snapshot["bodies"][4][:3]          # iiwa_link3, in the middle of the arm
        assert np.abs(pixel(driver, elbow) - BACKGROUND).sum() > 60, "nothing drawn where the arm is"
        places = [o["position"] for o in snapshot["objects"].values() if o["category"] == "B"]
        r, g, b = pixel(driver, places[0])
        assert b > r + 30 and b > g + 15, (r, g, b)  # a place's blue slab
        ee = pixel(driver, snapshot["ee_position"])
        assert ee[0] > 180 and ee[0] > ee[2] + 80, ee   # the orange handle, drawn over the flange


SAME_ORIGIN_STREAM = """
const done = arguments[arguments.length - 1];
const source = new EventSource(arguments[0]);
let messages = 0;
source.onmessage = () => { messages += 1; };
source.onerror = () => { done([source.readyState, messages]); source.close(); };
setTimeout(() => done(["open", messages]), 8000);
"""


@pytest.mark.slow
def test_another_sites_page_cannot_open_the_stream_or_read_the_model(viewer):
    runner, server = viewer
    with other_site() as elsewhere, chromium(f"--host-resolver-rules=MAP {REBOUND} 127.0.0.1") as driver:
        driver.set_script_timeout(20)
        driver.get(elsewhere)
        # the stream from another origin: refused (403), so the EventSource closes having had no message
        assert driver.execute_async_script(SAME_ORIGIN_STREAM, server.url + "state") == [2, 0]
        outcome = driver.execute_async_script("""
            const done = arguments[arguments.length - 1];
            fetch(arguments[0] + "model").then((r) => r.json()).then(() => done("read"), (e) => done("failed " + e.name));
        """, server.url)
        assert outcome == "failed TypeError"
        # a rebinding name: same origin to the browser, refused by the viewer
        driver.get(f"http://{REBOUND}:{server.port}/")
        assert driver.execute_async_script(SAME_ORIGIN_STREAM, "/state") == [2, 0]
        # the viewer's own page opens it
        driver.get(server.url)
        wait_for(lambda: driver.execute_script("return !!(window.nudgebot && window.nudgebot.state());"),
                 what="the viewer's own page to receive the stream")
    assert runner.drag.target() is None


@pytest.mark.slow
def test_dragging_the_handle_in_3d_moves_the_arm(carry_pot):
    from test_viewer import drag_handle_toward, release_mouse, targets_seen

    # a script without replies: the arm holds where it is until the mouse pulls it
    holding = replace(carry_pot, planner=replace(carry_pot.planner, replies=()))
    runner = SimRunner(holding)
    with running_page(runner) as driver:
        wait_for(lambda: driver.execute_script("const n = window.nudgebot; return n && n.model() && n.state();"),
                 what="the page to draw the arm")
        ee = np.array(runner.wait_state(0, 5.0)[1]["snapshot"]["ee_position"])
        aim = ee + [0.0, 0.15, 0.0]          # 15 cm to the left, at the hand's height
        with targets_seen(runner) as targets:
            drag_handle_toward(driver, runner, aim.tolist(), targets)
        release_mouse(driver)
        closest = min(targets, key=lambda t: np.linalg.norm(t - aim))
        assert np.linalg.norm(closest - aim) < 0.03, (closest, aim)   # the ray-cast put the target there
        events = runner.events_since(0)
        assert any(e["type"] == "drag_started" for e in events)
        after = np.array(runner.wait_state(0, 5.0)[1]["snapshot"]["ee_position"])
        assert after[1] - ee[1] > 0.02, (ee, after)   # pulled left: the arm went that way
