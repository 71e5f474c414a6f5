"""Teaching part 2 (issue 24) from outside the process, as an attacker sends: a flood of atlas computations
(each holds the simulation thread) from one raw websocket is rate-limited by the guard."""

from __future__ import annotations

import pytest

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


def test_a_flood_of_atlas_computations_is_rate_limited(demo):
    server, demo = demo
    port = server.get_port()
    client = WsClient(port, f"http://127.0.0.1:{port}").handshake()
    atlas = demo.gui.teach.atlas
    client.send(_update(atlas.gui_cells, 8))
    for _ in range(20):
        client.send(_update(atlas.gui_compute, True))
    client.send(_update(demo.gui.gui_lambda_p, 11.0))  # a barrier: handled after the clicks
    wait_until(lambda: demo.runner.frame.params.lambda_p == 11.0, what="barrier applied")
    wait_until(lambda: demo.runner.frame.atlas is not None, what="an atlas computed")
    computed = demo.runner.session.teaching.atlas.computed
    assert 1 <= computed <= 3, computed  # the burst of 2 (and at most one more at 0.5/s), not 20
    assert sum(demo.guard.dropped.values()) >= 20 - 3, demo.guard.dropped
    client.close()
