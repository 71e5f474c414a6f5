"""The demo as ``fi-demo`` starts it is guarded: a foreign page cannot drive it, a browser cannot make it
read a path, and one client cannot flood it with robot switches (end to end)."""

from __future__ import annotations

import pytest
from websockets.exceptions import InvalidStatus

from app import server as app_server
from app.guard.viser_hooks import gui_uuid
from tests.ws_client import WsClient, wait_until


@pytest.fixture
def demo():
    args = app_server.build_parser().parse_args(["--port", "0", "--ghosts", "none"])
    server, demo = app_server.start(args)
    yield server, demo
    demo.stop()
    server.stop()


def _update(handle, value) -> dict:
    return {"type": "GuiUpdateMessage", "uuid": gui_uuid(handle), "updates": {"value": value}}


def _client(server, origin: str | None = "own") -> WsClient:
    port = server.get_port()
    return WsClient(port, f"http://127.0.0.1:{port}" if origin == "own" else origin)


def _lambda_p_applied(demo, value: float) -> bool:
    return demo.runner.frame.params.lambda_p == value


def test_the_started_demo_refuses_a_foreign_page_and_obeys_its_own(demo):
    server, demo = demo
    assert demo.guard is not None
    with pytest.raises(InvalidStatus, match="403"):
        _client(server, "http://evil.example")
    own = _client(server).handshake()
    own.send(_update(demo.gui.gui_lambda_p, 7.0))
    wait_until(lambda: _lambda_p_applied(demo, 7.0), what="own page's lambda_p applied")
    assert demo.guard.refused.get("origin") == 1
    own.close()


def test_a_path_in_the_robot_dropdown_is_never_read(demo, tmp_path):
    server, demo = demo
    secret = tmp_path / "secret.urdf"
    secret.write_text("<robot name='x'/>")
    client = _client(server).handshake()
    client.send(_update(demo.gui.gui_robot, str(secret)))
    client.send(_update(demo.gui.gui_lambda_p, 9.0))  # a barrier: handled after the dropdown update
    wait_until(lambda: _lambda_p_applied(demo, 9.0), what="barrier applied")
    assert demo.guard.dropped.get("widget", 0) == 1, demo.guard.dropped
    assert demo.runner.frame.robot.name == "ur5"
    assert str(secret) not in demo.gui.gui_robot.options
    client.close()


def test_a_flood_of_robot_switches_from_one_client_is_rate_limited(demo):
    server, demo = demo
    client = _client(server).handshake()
    choices = [c for c in demo.gui.gui_robot.options if c != demo.gui.gui_robot.value]
    for i in range(20):
        client.send(_update(demo.gui.gui_robot, choices[i % len(choices)]))
    # A barrier the switches' installs keep (a new robot starts from the default gains, so a Λp barrier
    # could be undone by a switch that finished loading after it).
    client.send(_update(demo.gui.gui_speed_limit, 11.0))
    wait_until(lambda: demo.runner.frame.params.joint_speed_limit == 11.0, what="barrier applied")
    assert sum(demo.guard.dropped.values()) >= 20 - 3, demo.guard.dropped  # the burst passes, the rest not
    client.close()


def test_a_flood_of_atlas_computations_is_rate_limited(demo):
    """Each atlas holds the simulation thread; 20 clicks from one raw websocket compute 2 or 3."""
    server, demo = demo
    client = _client(server).handshake()
    atlas = demo.gui.teach.atlas
    client.send(_update(atlas.gui_cells, 8))
    for _ in range(20):
        client.send(_update(atlas.gui_compute, True))
    client.send(_update(demo.gui.gui_lambda_p, 11.0))  # a barrier: handled after the clicks
    wait_until(lambda: _lambda_p_applied(demo, 11.0), what="barrier applied")
    wait_until(lambda: demo.runner.frame.atlas is not None, what="an atlas computed")
    computed = demo.runner.session.teaching.atlas.computed
    assert 1 <= computed <= 3, computed  # the burst of 2 (and at most one more at 0.5/s), not 20
    assert sum(demo.guard.dropped.values()) >= 20 - 3, demo.guard.dropped
    client.close()
