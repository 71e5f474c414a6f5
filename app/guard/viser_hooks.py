"""Every access the guard makes to viser's private internals, in one place.

viser 1.1.1 offers no public hook to inspect a websocket handshake or an incoming message before it is
applied, so the guard reaches into its internals. That is acceptable only because ``pyproject.toml`` pins
``viser==1.1.1``: :func:`check_hook_points` verifies each internal at install time and raises
:class:`GuardHookError` naming what is missing, and a test calls it, so an upgrade cannot silently leave the
demo unguarded. Nothing else in ``app.guard`` touches a name starting with an underscore on a viser object.
"""

from __future__ import annotations

import hashlib
import inspect
from collections.abc import Awaitable, Callable
from typing import Any

import viser
import viser.infra._infra as viser_infra
from viser import _messages

from app.guard.errors import GuardHookError

PINNED_VISER = "1.1.1"

Recv = Callable[[], Awaitable[Any]]


def check_hook_points(server: viser.ViserServer) -> None:
    """Verify that every viser internal the guard uses exists and behaves as in viser 1.1.1.

    Raises:
        GuardHookError: naming the missing internal (viser was upgraded: re-check this module).
    """
    websock = getattr(server, "_websock_server", None)
    required = {
        "ViserServer._websock_server": websock,
        "WebsockServer._client_connect_cb": getattr(websock, "_client_connect_cb", None),
        "WebsockServer._client_disconnect_cb": getattr(websock, "_client_disconnect_cb", None),
        "WebsockServer._live_connections": getattr(websock, "_live_connections", None),
        "WebsockServer._broadcast_buffer": getattr(websock, "_broadcast_buffer", None),
        "AsyncMessageBuffer.max_window_size": getattr(
            getattr(websock, "_broadcast_buffer", None), "max_window_size", None
        ),
        "WebsockServer._client_state_from_id": getattr(websock, "_client_state_from_id", None),
        "WebsockServer._background_event_loop": getattr(websock, "_background_event_loop", None),
        "GuiApi._gui_input_handle_from_uuid": getattr(server.gui, "_gui_input_handle_from_uuid", None),
        "SceneApi._handle_from_transform_controls_name": getattr(
            server.scene, "_handle_from_transform_controls_name", None
        ),
        "SceneApi._owner_id": getattr(server.scene, "_owner_id", None),
        "ViserServer._thread_executor": getattr(server, "_thread_executor", None),
        "GuiApi._thread_executor": getattr(server.gui, "_thread_executor", None),
        "SceneApi._thread_executor": getattr(server.scene, "_thread_executor", None),
    }
    missing = [name for name, value in required.items() if value is None]
    # The guard filters what the receive loop reads by wrapping the connection's recv(): the loop must
    # still call it, with no arguments, once per message.
    consumer = getattr(viser_infra, "_message_consumer", None)
    if consumer is None or "websocket.recv()" not in inspect.getsource(consumer):
        missing.append("viser.infra._infra._message_consumer calling websocket.recv()")
    handler_source = inspect.getsource(viser_infra.WebsockServer._background_worker)
    if "self._live_connections[client_id] = connection" not in handler_source or (
        handler_source.index("self._live_connections[client_id] = connection")
        > handler_source.index("for cb in self._client_connect_cb")
    ):
        missing.append("WebsockServer registering the raw connection before the connect callbacks")
    if _source_digest(_ORIGINAL_PRODUCER) != PRODUCER_DIGEST:
        missing.append("viser.infra._infra._message_producer as in viser 1.1.1 (share_broadcast_encoding mirrors it)")
    if missing:
        raise GuardHookError(
            f"viser {viser.__version__} lacks what the websocket guard hooks into (written for viser "
            f"{PINNED_VISER}): {'; '.join(missing)}"
        )


def add_first_connect_callback(server: viser.ViserServer, callback: Callable[[Any], Awaitable[None]]) -> None:
    """Run ``callback(connection)`` for each new websocket before viser's own connect callbacks."""
    server._websock_server._client_connect_cb.insert(0, callback)


def add_disconnect_callback(server: viser.ViserServer, callback: Callable[[Any], Awaitable[None]]) -> None:
    """Run ``callback(connection)`` when a websocket closes (registered or not)."""
    server._websock_server._client_disconnect_cb.append(callback)


def raw_connection(server: viser.ViserServer, client_id: int) -> Any:
    """The ``websockets`` ServerConnection of a client (handshake headers, transport, recv)."""
    return server._websock_server._live_connections.get(client_id)


def live_client_count(server: viser.ViserServer) -> int:
    """Websockets open right now (including the ones still in their handshake)."""
    return len(server._websock_server._live_connections)


def wrap_recv(connection: Any, make_recv: Callable[[Recv], Recv]) -> None:
    """Replace the connection's ``recv`` (which viser's receive loop calls) by ``make_recv(original)``."""
    connection.recv = make_recv(connection.recv)


def set_max_message_size(connection: Any, max_bytes: int) -> None:
    """Refuse incoming frames over ``max_bytes`` on this connection (viser allows 50 MB for renders)."""
    # websockets reads this attribute for every frame it parses, so lowering it after the handshake holds.
    connection.protocol.max_message_size = max_bytes


def event_loop(server: viser.ViserServer) -> Any:
    """The asyncio loop that runs viser's websocket server."""
    return server._websock_server._background_event_loop


def input_handle(server: viser.ViserServer, client: Any, uuid: str) -> Any:
    """The GUI input handle ``uuid`` (the shared GUI's, else the client's own), or None."""
    handle = server.gui._gui_input_handle_from_uuid.get(uuid)
    if handle is None and client is not None:
        handle = client.gui._gui_input_handle_from_uuid.get(uuid)
    if handle is None or handle._impl.removed:
        return None
    return handle


def gui_uuid(handle: Any) -> str:
    """The uuid a GUI handle's messages carry."""
    return handle._impl.uuid


def transform_controls_handle(server: viser.ViserServer, client: Any, name: str, owner: str) -> Any:
    """The gizmo ``name`` in the scope ``owner`` names (``""`` the shared scene, else a client's), or None."""
    scene = server.scene if owner == server.scene._owner_id else getattr(client, "scene", None)
    if scene is None or scene._owner_id != owner:
        return None
    return scene._handle_from_transform_controls_name.get(name)


def send_gui_value(connection: Any, uuid: str, value: Any) -> None:
    """Queue ``{"value": value}`` for one GUI element to one client (the value in force, after a rejection)."""
    connection.queue_message(_messages.GuiUpdateMessage(uuid, {"value": value}))


def send_pose(connection: Any, name: str, owner: str, position: Any, wxyz: Any) -> None:
    """Queue a scene node's pose to one client (the gizmo pose in force, after a rejection)."""
    messages = (
        _messages.SetPositionMessage(name, tuple(float(x) for x in position)),
        _messages.SetOrientationMessage(name, tuple(float(x) for x in wxyz)),
    )
    for message in messages:
        message.owner = owner  # the scope whose variant the client should move
        connection.queue_message(message)


def message_class(type_name: str) -> type | None:
    """viser's message class called ``type_name`` (the ``"type"`` a client sends), or None."""
    return _messages.Message._subclass_from_type_string().get(type_name)


def outgoing_buffer_sizes(server: viser.ViserServer) -> tuple[int, dict[int, int]]:
    """Messages held in the shared broadcast buffer, and in each client's own buffer (diagnostics)."""
    websock = server._websock_server
    per_client = {
        cid: len(state.message_buffer.message_from_id) for cid, state in websock._client_state_from_id.items()
    }
    return len(websock._broadcast_buffer.message_from_id), per_client


# -- one encoding per broadcast window (app.guard.broadcast) ----------------------------------------------------

_ORIGINAL_PRODUCER = viser_infra._message_producer
PRODUCER_DIGEST = "8283328d06cfa014576888930c49a857a2d79892dc89f9694444895945018ea3"
"""sha256 of viser 1.1.1's ``_message_producer`` source: the loop :func:`_shared_producer` mirrors line by line."""
_ENCODER_ATTRIBUTE = "_fi_demo_shared_encoder"
BROADCAST_WINDOW_MESSAGES = 2048
"""Most messages in one broadcast frame (viser: 128)."""

append_aligned_buffers = viser_infra._append_aligned_buffers
"""viser's 8-byte-aligned layout of the binary buffers after the msgpack part of a frame."""
remap_binary_placeholders = viser_infra._remap_binary_placeholder_indices
"""viser's rewrite of a serialised message's ``__binary_index`` placeholders through a list (in place)."""


def _source_digest(function: Callable) -> str:
    return hashlib.sha256(inspect.getsource(function).encode()).hexdigest()


def share_broadcast_encoding(server: viser.ViserServer, encoder: Any) -> None:
    """Send every client the frames ``encoder`` (a :class:`app.guard.broadcast.SharedEncoder`) makes.

    viser's ``ws_handler`` looks up the module-level ``_message_producer`` once per connection; it is replaced
    (once per process) by :func:`_shared_producer`, which behaves exactly as viser's for every buffer except
    the broadcast buffer of a server passed here, whose windows it encodes through the shared encoder.
    """
    buffer = server._websock_server._broadcast_buffer
    setattr(buffer, _ENCODER_ATTRIBUTE, encoder)
    # viser cuts windows at 128 messages: the initial scene (~430 messages for a UR5 and its ghosts) then
    # spans several frames, and equal mesh buffers in different frames cannot be sent once. A window of the
    # whole scene lets the encoder send every distinct buffer once; live windows stay far below this.
    buffer.max_window_size = max(buffer.max_window_size, BROADCAST_WINDOW_MESSAGES)
    viser_infra._message_producer = _shared_producer


async def _shared_producer(websocket: Any, buffer: Any, client_id: int, backlog_done_message: Any = None) -> None:
    """viser 1.1.1's ``_message_producer`` with the window's encoding taken from the shared encoder."""
    encoder = getattr(buffer, _ENCODER_ATTRIBUTE, None)
    if encoder is None:  # a per-client buffer (its messages go to one client only), or an unguarded server
        await _ORIGINAL_PRODUCER(websocket, buffer, client_id, backlog_done_message)
        return
    window_generator = buffer.window_generator(client_id, backlog_done_message=backlog_done_message)
    last_stamp = 0.0
    try:
        while not buffer.done:
            try:
                outgoing = await window_generator.__anext__()
            except StopAsyncIteration:
                break
            frame, last_stamp = encoder.frame(outgoing, last_stamp)
            await websocket.send(frame)
    finally:
        await window_generator.aclose()  # as viser does: run the generator's cleanup now, not at GC


def replace_thread_executor(server: viser.ViserServer, executor: Any) -> None:
    """Run viser's callbacks on ``executor`` instead of its ``ThreadPoolExecutor(32)`` (whose threads never end).

    The server's GUI and scene APIs keep the executor they were built with; each new client's takes the
    server's at connection time.
    """
    old = server._thread_executor
    server._thread_executor = executor
    server.gui._thread_executor = executor
    server.scene._thread_executor = executor
    old.shutdown(wait=False)  # lets the threads it may have started end once idle
