"""Protocol-level tests of app.guard: raw websocket clients speak viser's msgpack messages to a real server.

Each test would pass its crafted message straight into viser without the guard (and fail). Negative checks
("not applied") use a barrier: after the bad message the same client sets a marker widget, and messages of
one connection are handled in order, so once the marker is applied the bad message has been handled too.
"""

from __future__ import annotations

import inspect
import logging
import math
import types

import msgspec
import numpy as np
import pytest
import viser
from websockets.exceptions import InvalidStatus

from app.guard import (
    GuardConfigError,
    GuardHookError,
    GuardLimits,
    Origin,
    OriginPolicy,
    RateLimit,
    TokenBucket,
    install_guard,
)
from app.guard.admission import AdmissionLimits
from app.guard.viser_hooks import check_hook_points, gui_uuid
from tests.ws_client import StalledClient, WsClient, gui_value_update, wait_until


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def served(clock):
    """A guarded server with a marker number widget (the barrier); yields (server, guard, marker)."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    guard = install_guard(server, allowed_origins=("http://classroom.example:9000",), clock=clock)
    marker = server.gui.add_number("marker", 0)
    yield server, guard, marker
    server.stop()


def own_origin(server: viser.ViserServer) -> str:
    return f"http://127.0.0.1:{server.get_port()}"


def connect(server: viser.ViserServer, origin: str | None = "own") -> WsClient:
    return WsClient(server.get_port(), own_origin(server) if origin == "own" else origin)


def update(handle, value, **extra) -> dict:
    return {"type": "GuiUpdateMessage", "uuid": gui_uuid(handle), "updates": {"value": value, **extra}}


def barrier(client: WsClient, marker) -> None:
    """Wait until everything ``client`` sent before has been handled by the server."""
    target = marker.value + 1
    client.send(update(marker, target))
    wait_until(lambda: marker.value == target, what="marker applied")


def gizmo_update(name: str, position, wxyz=(1.0, 0.0, 0.0, 0.0)) -> dict:
    return {"type": "TransformControlsUpdateMessage", "name": name, "wxyz": list(wxyz), "position": list(position)}


# -- hook points ---------------------------------------------------------------------------------------------


def test_hook_points_exist_in_the_pinned_viser(served):
    server, _, _ = served
    check_hook_points(server)  # raises GuardHookError if an upgrade moved what the guard hooks into


def test_missing_hook_points_fail_loudly():
    stand_in = types.SimpleNamespace(_websock_server=object(), gui=object(), scene=object())
    with pytest.raises(GuardHookError, match=r"lacks what the websocket guard hooks into.*on_client_connect"):
        install_guard(stand_in)


def test_another_viser_version_or_absent_sources_fail_loudly(served, monkeypatch):
    server, _, _ = served
    monkeypatch.setattr(viser, "__version__", "1.2.0")
    with pytest.raises(GuardHookError, match=r"viser 1.1.1 \(installed: 1.2.0\)"):
        check_hook_points(server)
    monkeypatch.undo()

    def no_source(function):
        raise OSError("could not get source code")

    monkeypatch.setattr(inspect, "getsource", no_source)
    with pytest.raises(GuardHookError, match=r"cannot read the source of viser's .*could not get source code"):
        check_hook_points(server)


def test_the_guard_sees_every_message(served):
    server, guard, marker = served
    client = connect(server).handshake()
    client.send(b"\xc1 not msgpack")
    barrier(client, marker)
    assert guard.dropped == {"malformed": 1}


# -- origin --------------------------------------------------------------------------------------------------


def refused_status(server: viser.ViserServer, origin: str | None = "own") -> int:
    """The HTTP status a websocket handshake is refused with (fails if a websocket opens)."""
    with pytest.raises(InvalidStatus) as refused:
        connect(server, origin)
    return refused.value.response.status_code


def test_foreign_origin_is_refused_in_the_handshake_and_logged_once(served, caplog):
    server, guard, _ = served
    for _ in range(3):
        assert refused_status(server, "http://evil.example") == 403
    lines = [r.getMessage() for r in caplog.records if "evil.example" in r.getMessage()]
    assert len(lines) == 1 and "refused a websocket from origin 'http://evil.example'" in lines[0]
    assert guard.refused == {"origin": 3} and guard.client_count == 0


@pytest.mark.parametrize(
    "origin",
    ["own", "localhost", "[::1]", "http://classroom.example:9000", None],
    ids=["own", "localhost", "ipv6-loopback", "allowed", "no-origin-header"],
)
def test_own_allowed_and_scriptless_origins_are_served(served, origin):
    server, _, marker = served
    port = server.get_port()
    if origin in ("localhost", "[::1]"):
        origin = f"http://{origin}:{port}"
    client = connect(server, origin).handshake()
    barrier(client, marker)


@pytest.mark.parametrize(
    "origin",
    ["null", "http://127.0.0.1:1", "http://127.0.0.1.evil.example:{port}", "file://", "http://classroom.example:9001"],
)
def test_near_miss_origins_are_refused(served, origin):
    server, _, _ = served
    assert refused_status(server, origin.format(port=server.get_port())) == 403


def test_origin_policy_on_every_interface_accepts_the_address_the_page_came_from():
    policy = OriginPolicy("0.0.0.0", 8080)
    assert policy.accepts("http://192.168.1.20:8080", "192.168.1.20:8080")
    assert not policy.accepts("http://192.168.1.20:8080", "127.0.0.1:8080")  # another site's page
    assert not policy.accepts("http://evil.example:8080", "evil.example:8080")  # DNS rebinding
    assert policy.accepts("http://localhost:8080", "localhost:8080")
    assert not OriginPolicy("127.0.0.1", 8080).accepts("http://192.168.1.20:8080", "192.168.1.20:8080")


@pytest.mark.parametrize(
    "text",
    [
        "evil.example",
        "ftp://x:1",
        "http://x:1/path",
        "http://x:99999",
        "null",
        "",
        "http://*",
        "http://a b",
        "http://a\x00",
    ],
)
def test_allowed_origins_must_be_origins(text):
    with pytest.raises(GuardConfigError, match=r"invalid origin .*expected scheme://host\[:port\]"):
        Origin.from_text(text)


# -- GuiUpdateMessage keys (11.3) ----------------------------------------------------------------------------


def test_update_cb_key_cannot_disable_a_button(served):
    server, _, marker = served
    button = server.gui.add_button("Reset")
    clicks = []
    button.on_click(lambda _: clicks.append(1))
    attacker, user = connect(server).handshake(), connect(server).handshake()
    attacker.send({"type": "GuiUpdateMessage", "uuid": gui_uuid(button), "updates": {"update_cb": []}})
    barrier(attacker, marker)
    user.send(update(button, True))
    wait_until(lambda: clicks == [1], what="the click reaches the callback")


def test_sync_cb_key_cannot_break_a_slider(served):
    server, _, marker = served
    slider = server.gui.add_slider("Λo", 0.0, 10.0, 0.1, 1.0)
    attacker, user = connect(server).handshake(), connect(server).handshake()
    attacker.send({"type": "GuiUpdateMessage", "uuid": gui_uuid(slider), "updates": {"sync_cb": 5}})
    attacker.send(update(slider, 2.0, sync_cb=5))  # a value riding along is applied without the key
    barrier(attacker, marker)
    assert slider.value == 2.0
    user.send(update(slider, 3.0))
    attacker.wait_for(lambda m: m["type"] == "GuiUpdateMessage" and m["updates"].get("value") == 3.0)
    assert slider.value == 3.0


def test_removed_key_cannot_break_a_checkbox(served):
    server, _, marker = served
    pause = server.gui.add_checkbox("Pause", False)
    attacker, user = connect(server).handshake(), connect(server).handshake()
    attacker.send({"type": "GuiUpdateMessage", "uuid": gui_uuid(pause), "updates": {"removed": True}})
    barrier(attacker, marker)
    user.send(update(pause, True))
    wait_until(lambda: pause.value is True, what="Pause still works")


# -- widget values (11.1, 13.3, 13.4) ------------------------------------------------------------------------


def _widgets(server):
    gui = server.gui
    return {
        "dropdown": gui.add_dropdown("Robot", ("ur5", "panda"), initial_value="ur5"),
        "slider": gui.add_slider("Λp", 0.0, 10.0, 0.1, 1.0),
        "int_slider": gui.add_slider("steps", 0, 10, 1, 5),
        "number": gui.add_number("gain", 1.0, min=0.0, max=5.0),
        "checkbox": gui.add_checkbox("Pause", False),
        "text": gui.add_text("name", "arm"),
        "vector": gui.add_vector3("offset", (0.0, 0.0, 0.0), min=(-1.0, -1.0, -1.0), max=(1.0, 1.0, 1.0)),
        "rgb": gui.add_rgb("colour", (10, 20, 30)),
        "group": gui.add_button_group("mode", ("a", "b")),
        "button": gui.add_button("Export"),
    }


BAD_VALUES = [
    ("dropdown", "/etc/shadow"),
    ("dropdown", 1),
    ("slider", -1.0),
    ("slider", 1e300),
    ("slider", math.nan),
    ("slider", math.inf),
    ("slider", True),
    ("slider", "5"),
    ("slider", [5.0]),
    ("int_slider", 2.5),
    ("number", 6.0),
    ("checkbox", "false"),
    ("checkbox", 1),
    ("text", "x" * 1001),
    ("text", 5),
    ("vector", [0.0, 0.0]),
    ("vector", [0.0, 0.0, 2.0]),
    ("vector", [0.0, 0.0, math.nan]),
    ("rgb", [0, 0, 256]),
    ("rgb", [0.5, 0, 0]),
    ("group", "c"),
    ("button", False),
]


@pytest.mark.parametrize(("kind", "value"), BAD_VALUES, ids=[f"{k}-{v!r}"[:40] for k, v in BAD_VALUES])
def test_bad_values_are_dropped_and_the_sender_shown_the_value_in_force(served, kind, value):
    server, guard, marker = served
    widgets = _widgets(server)
    handle = widgets[kind]
    clicks = []
    widgets["button"].on_click(lambda _: clicks.append(1))
    before = handle.value
    sender, viewer = connect(server).handshake(), connect(server).handshake()
    sender.send(update(handle, value))
    barrier(sender, marker)
    assert handle.value == before and clicks == []
    assert sum(guard.dropped.values()) == 1
    if kind != "button":  # a button has no value to show
        echo = sender.wait_for(gui_value_update(gui_uuid(handle)))
        assert echo["updates"]["value"] == (list(before) if isinstance(before, tuple) else before)
    viewer.pump(0.2)
    assert not [m for m in viewer.messages if gui_value_update(gui_uuid(handle))(m)]


GOOD_VALUES = [
    ("dropdown", "panda", "panda"),
    ("slider", 10, 10.0),
    ("int_slider", 7, 7),
    ("number", 0.5, 0.5),
    ("checkbox", True, True),
    ("text", "base", "base"),
    ("vector", [0.5, -1, 1.0], (0.5, -1.0, 1.0)),
    ("rgb", [0, 128, 255], (0, 128, 255)),
    ("group", "b", "b"),
]


@pytest.mark.parametrize(("kind", "value", "applied"), GOOD_VALUES, ids=[g[0] for g in GOOD_VALUES])
def test_good_values_are_applied(served, kind, value, applied):
    server, guard, _ = served
    handle = _widgets(server)[kind]
    connect(server).handshake().send(update(handle, value))
    wait_until(lambda: handle.value == applied, what=f"{kind} set to {applied!r}")
    assert guard.dropped == {}


def test_updates_for_unknown_widgets_and_disabled_ones_are_dropped(served):
    server, guard, marker = served
    slider = server.gui.add_slider("Λp", 0.0, 10.0, 0.1, 1.0, disabled=True)
    client = connect(server).handshake()
    client.send({"type": "GuiUpdateMessage", "uuid": "no-such-widget", "updates": {"value": 1}})
    client.send(update(slider, 2.0))
    barrier(client, marker)
    assert slider.value == 1.0 and guard.dropped == {"widget": 2}


def test_widgets_created_after_a_client_joined_are_guarded(served):
    server, _, marker = served
    client = connect(server).handshake()
    barrier(client, marker)
    late = server.gui.add_dropdown("late", ("a", "b"), initial_value="a")
    client.send(update(late, "/etc/passwd"))
    barrier(client, marker)
    assert late.value == "a"


# -- gizmo poses (13.2) --------------------------------------------------------------------------------------

BAD_POSES = [
    ([0.3], (1.0, 0.0, 0.0, 0.0)),
    ([math.nan, 0.0, 0.0], (1.0, 0.0, 0.0, 0.0)),
    ([math.inf, 0.0, 0.0], (1.0, 0.0, 0.0, 0.0)),
    (["a", 0.0, 0.0], (1.0, 0.0, 0.0, 0.0)),
    ([True, 0.0, 0.0], (1.0, 0.0, 0.0, 0.0)),
    ([1e300, 0.0, 0.0], (1.0, 0.0, 0.0, 0.0)),
    ([0.1, 0.2, 0.3], (0.0, 0.0, 0.0, 0.0)),
    ([0.1, 0.2, 0.3], (2.0, 0.0, 0.0, 0.0)),
    ([0.1, 0.2, 0.3], (1.0, 0.0, 0.0)),
]


@pytest.mark.parametrize(("position", "wxyz"), BAD_POSES, ids=[repr(p)[:30] for p in BAD_POSES])
def test_bad_gizmo_poses_are_dropped_before_anyone_sees_them(served, position, wxyz):
    server, _, marker = served
    gizmo = server.scene.add_transform_controls("/target", position=(0.4, 0.0, 0.5))
    moves = []
    gizmo.on_update(lambda _: moves.append(1))
    sender, viewer = connect(server).handshake(), connect(server).handshake()
    sender.send(gizmo_update("/target", position, wxyz))
    barrier(sender, marker)
    np.testing.assert_array_equal(gizmo.position, [0.4, 0.0, 0.5])
    assert moves == []
    echo = sender.wait_for(lambda m: m["type"] == "SetPositionMessage" and m["name"] == "/target")
    assert echo["position"] == [0.4, 0.0, 0.5]
    viewer.pump(0.2)
    assert not [m for m in viewer.messages if m["type"] == "SetPositionMessage" and m["position"] != [0.4, 0.0, 0.5]]


def test_good_gizmo_pose_is_applied_and_shown_to_other_viewers(served):
    server, _, _ = served
    gizmo = server.scene.add_transform_controls("/target")
    sender, viewer = connect(server).handshake(), connect(server).handshake()
    sender.send(gizmo_update("/target", [0.1, 0.2, 0.3], (0.0, 1.0, 0.0, 0.0)))
    viewer.wait_for(lambda m: m["type"] == "SetPositionMessage" and m["position"] == [0.1, 0.2, 0.3])
    np.testing.assert_allclose(gizmo.wxyz, [0.0, 1.0, 0.0, 0.0])


# -- share URL (13.1) ----------------------------------------------------------------------------------------


def test_share_url_request_is_refused_and_logged_once(served, monkeypatch, caplog):
    server, _, marker = served
    calls = []
    monkeypatch.setattr(server, "request_share_url", lambda *a, **k: calls.append(1))
    client = connect(server).handshake()
    for _ in range(3):
        client.send({"type": "ShareUrlRequest"})
    barrier(client, marker)
    assert calls == []
    assert len([r for r in caplog.records if "ShareUrlRequest refused" in r.getMessage()]) == 1


# -- garbage frames (11.9) -----------------------------------------------------------------------------------

GARBAGE = [
    b"\xc1\xc1 not msgpack",
    "a text frame",
    {"type": "NoSuchMessage"},
    {"type": "GuiUpdateMessage", "uuid": "x"},
    {"type": "GuiUpdateMessage", "uuid": 5, "updates": {}},
    {"type": "ViewerCameraMessage", "wxyz": "q"},
    {"type": "TransformControlsUpdateMessage", "name": "/t", "wxyz": [1, 0, 0, 0], "position": [0, 0, 0], "x": 1},
    {"no": "type"},
    [1, 2, 3],
]


def test_garbage_is_one_log_line_per_offender_and_everyone_else_is_served(served, caplog, capfd):
    server, guard, marker = served
    slider = server.gui.add_slider("Λp", 0.0, 10.0, 0.1, 1.0)
    offenders = [connect(server).handshake() for _ in range(2)]
    good = connect(server).handshake()
    for offender in offenders:
        for frame in GARBAGE * 3:
            offender.send(frame if isinstance(frame, (bytes, str, dict)) else msgspec.msgpack.encode(frame))
        barrier(offender, marker)
    good.send(update(slider, 4.0))
    wait_until(lambda: slider.value == 4.0, what="the good client still served")
    assert guard.dropped == {"malformed": 2 * 3 * len(GARBAGE)}
    lines = [r.getMessage() for r in caplog.records if r.name == "app.guard"]
    assert len(lines) == 2 and all("dropped" in line for line in lines)
    assert "Traceback" not in capfd.readouterr().err
    assert not [r for r in caplog.records if r.exc_info]


def test_oversized_frames_close_only_the_sender(served):
    server, _, marker = served
    big, good = connect(server).handshake(), connect(server).handshake()
    big.send(b"\x00" * (2**20 + 1))
    assert big.wait_closed() == 1009  # websockets' "message too big"
    barrier(good, marker)


# -- handshake (13.4) ----------------------------------------------------------------------------------------


def test_clients_that_never_registered_change_nothing(served):
    server, guard, marker = served
    slider = server.gui.add_slider("Λp", 0.0, 10.0, 0.1, 1.0)
    gizmo = server.scene.add_transform_controls("/target")
    client = connect(server)  # no camera message
    client.send(update(slider, 5.0))
    client.send(gizmo_update("/target", [0.1, 0.2, 0.3]))
    client.handshake()
    barrier(client, marker)
    assert slider.value == 1.0 and guard.dropped == {"unregistered": 2}
    np.testing.assert_array_equal(gizmo.position, [0.0, 0.0, 0.0])


def test_big_values_are_dropped_by_size_before_their_elements_are_walked(served):
    # A 1 MB list was walked element by element in Python (0.7-2 s each) before the registration check;
    # now an unregistered sender's message is dropped after reading its type, and a registered one's by the
    # size its widget can need ("size", not "malformed": the walk never ran).
    server, guard, marker = served
    slider = server.gui.add_slider("Λp", 0.0, 10.0, 0.1, 1.0)
    text = server.gui.add_text("note", "")
    huge = update(slider, [0.5] * 100_000)
    stranger = connect(server)  # never registers
    stranger.send(huge)
    client = connect(server).handshake()
    client.send(huge)
    client.send(update(text, "é" * 1000))  # 1,000 characters of 2 bytes: within the text field's size
    barrier(client, marker)
    stranger.handshake()
    barrier(stranger, marker)
    assert guard.dropped == {"unregistered": 1, "size": 1} and text.value == "é" * 1000


# -- rate limits (13.5) --------------------------------------------------------------------------------------


def test_rate_limited_button_runs_burst_then_sustained_rate_per_peer_address(served, clock):
    server, guard, marker = served
    export = server.gui.add_button("Export CSV")
    runs = []
    export.on_click(lambda event: runs.append(event.client_id))
    guard.rate_limit(export, per_second=0.5, burst=2)
    first = connect(server).handshake()
    barrier(first, marker)  # viser has registered the client (its notice needs the client handle)
    for _ in range(30):
        first.send(update(export, True))
    barrier(first, marker)
    first.wait_for(lambda m: m["type"] == "NotificationShowMessage" and "Export CSV" in str(m))
    assert len(runs) == 2
    first.close()
    again = connect(server).handshake()  # a new connection from the same address: no fresh budget
    again.send(update(export, True))
    barrier(again, marker)
    assert len(runs) == 2
    other = WsClient(server.get_port(), own_origin(server), source="127.0.0.2").handshake()
    other.send(update(export, True))  # another address has its own budget
    wait_until(lambda: len(runs) == 3, what="2 + 1 exports")
    clock.now += 2.0  # one more token for the first address
    for _ in range(5):
        again.send(update(export, True))
    wait_until(lambda: len(runs) == 4, what="one more export")
    barrier(again, marker)
    assert len(runs) == 4 and guard.dropped == {"rate": 28 + 1 + 4}


def test_a_named_budget_is_shared_until_forgotten_and_an_unlimited_widget_is_free(served, clock):
    # A classroom seat's widgets share "<seat>/export"; a view that stops unlimits its widgets, and a seat
    # that is freed forgets its budgets, so that the next one under that name starts full.
    server, guard, marker = served
    runs: list[str] = []

    def button(label: str):
        handle = server.gui.add_button(label)
        handle.on_click(lambda _event: runs.append(label))
        return handle

    a, b = button("A"), button("B")
    for handle in (a, b):
        guard.rate_limit(handle, per_second=1e-3, burst=1, budget="seat1/export")
    client = connect(server).handshake()
    barrier(client, marker)
    client.send(update(a, True))
    client.send(update(b, True))  # the budget A spent
    barrier(client, marker)
    assert runs == ["A"] and guard.dropped == {"rate": 1}
    guard.unlimit(a)
    for _ in range(3):
        client.send(update(a, True))
    late = button("late")
    guard.rate_limit(late, per_second=1e-3, burst=1, budget="seat1/export")  # the same name: nothing left
    client.send(update(late, True))
    barrier(client, marker)
    assert runs == ["A"] * 4 and guard.dropped == {"rate": 2}
    guard.forget_budgets("seat1/")
    fresh = button("fresh")
    guard.rate_limit(fresh, per_second=1e-3, burst=1, budget="seat1/export")  # a new seat under that name
    client.send(update(fresh, True))
    wait_until(lambda: runs[-1:] == ["fresh"], what="the fresh budget's click")
    assert guard.dropped == {"rate": 2}


def test_token_bucket_refills_at_its_rate():
    clock = FakeClock()
    bucket = TokenBucket(RateLimit(per_second=2.0, burst=3.0), clock)
    assert [bucket.take() for _ in range(4)] == [True, True, True, False]
    clock.now += 0.5
    assert [bucket.take(), bucket.take()] == [True, False]
    clock.now += 100.0
    assert sum(bucket.take() for _ in range(10)) == 3


@pytest.mark.parametrize(
    ("per_second", "burst", "match"),
    [(0.0, 1.0, "per_second=0.0"), (math.inf, 1.0, "per_second=inf"), (1.0, 0.5, "burst=0.5")],
)
def test_rate_limit_parameters_are_checked(per_second, burst, match):
    with pytest.raises(GuardConfigError, match=match):
        RateLimit(per_second=per_second, burst=burst)


def test_message_flood_is_cut_to_the_per_client_rate(served, clock):
    server, guard, marker = served
    client = connect(server).handshake()
    for _ in range(1500):
        client.send(update(marker, 0))
    wait_until(lambda: guard.dropped.get("flood") == 501, what="the flood handled")
    clock.now += 1.0  # the barrier gets a fresh token
    barrier(client, marker)
    assert guard.dropped == {"flood": 501}  # 1 camera + 1500 updates, 1000 pass


# -- capacity and stalled readers (13.8) ---------------------------------------------------------------------


def test_clients_beyond_the_cap_are_refused():
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        guard = install_guard(server, limits=GuardLimits(admission=AdmissionLimits(max_clients=2)))
        clients = [connect(server).handshake() for _ in range(2)]
        assert refused_status(server) == 503
        clients[0].close()
        wait_until(lambda: guard.client_count == 1 and guard.admission.open_count == 1, what="a seat freed")
        connect(server).handshake().wait_for(lambda m: m["type"] == "ReplayDoneMessage")
    finally:
        server.stop()


def test_a_client_that_stops_reading_is_dropped():
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        guard = install_guard(server, limits=GuardLimits(stall_timeout=1.0))
        # 24 MB of points: more than the socket buffers hold, so an unread download stays queued.
        points = np.random.default_rng(0).random((2_000_000, 3), dtype=np.float32)
        server.scene.add_point_cloud("/cloud", points, colors=(255, 0, 0))
        stalled = StalledClient(server.get_port())
        wait_until(lambda: guard.refused.get("stalled") == 1, timeout=20.0, what="the stalled client dropped")
        wait_until(lambda: guard.client_count == 0, what="its state released")
        stalled.close()
    finally:
        server.stop()


def test_a_client_with_too_much_unread_is_dropped_before_its_stall_timeout():
    # The clock never moves, so the stall timeout cannot fire: only max_unsent_bytes can drop the client.
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        limits = GuardLimits(stall_timeout=1e9, max_unsent_bytes=2**20)
        guard = install_guard(server, limits=limits, clock=FakeClock())
        points = np.random.default_rng(0).random((2_000_000, 3), dtype=np.float32)  # 24 MB
        server.scene.add_point_cloud("/cloud", points, colors=(255, 0, 0))
        stalled = StalledClient(server.get_port())
        wait_until(lambda: guard.refused.get("stalled") == 1, what="the client over max_unsent_bytes dropped")
        wait_until(lambda: guard.client_count == 0, what="its state released")
        stalled.close()
    finally:
        server.stop()


def test_memory_is_given_back_when_the_last_client_leaves(served):
    server, guard, marker = served
    assert guard._trim is not None  # glibc (the CI's Linux) has malloc_trim
    calls = []
    real = guard._trim
    guard._trim = lambda pad: calls.append(pad) or real(pad)
    first, second = connect(server).handshake(), connect(server).handshake()
    barrier(second, marker)
    first.close()
    wait_until(lambda: guard.client_count == 1, what="one client left")
    assert calls == []  # another client is still served
    second.close()
    wait_until(lambda: calls == [0], what="malloc_trim(0) after the last client")
    assert guard.encoder.kept_bytes == 0


def test_guard_logs_under_its_own_logger(served, caplog):
    server, _, marker = served
    caplog.set_level(logging.WARNING, logger="app.guard")
    client = connect(server).handshake()
    client.send({"type": "NoSuchMessage"})
    barrier(client, marker)
    assert [r.name for r in caplog.records] == ["app.guard"]
