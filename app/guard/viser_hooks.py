"""Every access the guard makes to viser's private internals, in one place, each named once with its why.

viser 1.1.1 offers no public hook to inspect a websocket handshake or an incoming message before it is
applied, so the guard reaches into its internals. That is acceptable only because ``pyproject.toml`` pins
``viser==1.1.1``: :func:`check_hook_points` verifies each internal (and the version) at install time and
raises :class:`GuardHookError` naming what is missing, and a test calls it, so an upgrade cannot silently
leave the demo unguarded. Nothing else in ``app.guard`` touches a name starting with an underscore on a
viser object. The private surface, and why each piece is needed:

=========================================================  =============================================
``ViserServer._websock_server``                            the websocket layer (its *public* connect and
                                                           disconnect callbacks and message buffers)
``WebsockServer._live_connections``                        a client's ``websockets`` connection: its
                                                           ``recv`` is wrapped, its frame size lowered
``WebsockServer.disconnect_all_clients``                   (public) closing connections that predate the
                                                           guard
``WebsockServer._background_event_loop``                   the loop, to find the ``websockets`` server
                                                           whose ``process_request`` refuses handshakes
``GuiApi._gui_input_handle_from_uuid``, ``handle._impl``   a widget from the uuid a message names, and
                                                           the uuid and removed flag of a widget
``SceneApi._owner_id``,                                    a gizmo from the name and scope a message
``SceneApi._handle_from_transform_controls_name``          names
``viser._messages`` (the module), ``Message.               the message classes: their field annotations
_subclass_from_type_string``                               (the schema), and the echoes the guard sends
``viser.infra._infra._message_producer``,                  one encoding per broadcast window
``_append_aligned_buffers``,                               (:mod:`app.guard.broadcast`)
``_remap_binary_placeholder_indices``
``ViserServer/GuiApi/SceneApi._thread_executor``           callback threads that end when idle
=========================================================  =============================================

Beside viser, the guard sets two attributes of the ``websockets`` library (``Server.process_request``, the
documented handshake hook, and ``connection.recv``) and one public field of viser's buffers
(``AsyncMessageBuffer.message_event``, :mod:`app.guard.loop_event`).
"""

from __future__ import annotations

import gc
import hashlib
import inspect
from collections.abc import Awaitable, Callable
from typing import Any

import viser
import viser.infra._infra as viser_infra
import websockets.asyncio.server
from viser import _messages

from app.guard.errors import GuardHookError
from app.guard.loop_event import LoopBoundEvent

PINNED_VISER = "1.1.1"

Recv = Callable[[], Awaitable[Any]]
HandshakeCheck = Callable[[Any, Any], Any]
"""``check(connection, request)``: None to go on (viser serves the request), else a ``websockets`` Response."""


def _websock(server: viser.ViserServer) -> Any:
    return server._websock_server


def _source(function: Any) -> str:
    """The source of a viser function (GuardHookError when viser was installed without its sources)."""
    try:
        return inspect.getsource(function)
    except (OSError, TypeError) as exc:
        raise GuardHookError(
            f"cannot read the source of viser's {getattr(function, '__qualname__', function)!r} ({exc}): the "
            "websocket guard checks the internals it hooks into against viser's sources"
        ) from None


def check_hook_points(server: viser.ViserServer) -> None:
    """Verify that every viser internal the guard uses exists and behaves as in viser 1.1.1.

    Raises:
        GuardHookError: naming the missing internal (viser was upgraded: re-check this module).
    """
    missing = []
    if getattr(viser, "__version__", None) != PINNED_VISER:
        missing.append(f"viser {PINNED_VISER} (installed: {getattr(viser, '__version__', 'unknown')})")
    websock = getattr(server, "_websock_server", None)
    required = {
        "ViserServer._websock_server": websock,
        "WebsockServer.on_client_connect": getattr(websock, "on_client_connect", None),
        "WebsockServer.on_client_disconnect": getattr(websock, "on_client_disconnect", None),
        "WebsockServer._live_connections": getattr(websock, "_live_connections", None),
        "WebsockServer.disconnect_all_clients": getattr(websock, "disconnect_all_clients", None),
        "WebsockServer.get_message_buffer": getattr(websock, "get_message_buffer", None),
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
    missing += [name for name, value in required.items() if value is None]
    if missing:  # the source checks below need these
        _refuse(missing)
    buffer = websock.get_message_buffer()
    if not hasattr(buffer, "max_window_size") or not hasattr(buffer, "message_event"):
        missing.append("AsyncMessageBuffer.max_window_size and .message_event")
    # The guard filters what the receive loop reads by wrapping the connection's recv(): the loop must
    # still call it, with no arguments, once per message.
    consumer = getattr(viser_infra, "_message_consumer", None)
    if consumer is None or "websocket.recv()" not in _source(consumer):
        missing.append("viser.infra._infra._message_consumer calling websocket.recv()")
    handler_source = _source(viser_infra.WebsockServer._background_worker)
    if "self._live_connections[client_id] = connection" not in handler_source or (
        handler_source.index("self._live_connections[client_id] = connection")
        > handler_source.index("for cb in self._client_connect_cb")
    ):
        missing.append("WebsockServer registering the raw connection before the connect callbacks")
    if "process_request=" not in handler_source or _websockets_server(server) is None:
        missing.append("one websockets.asyncio.server.Server (with process_request) serving this port")
    if _source_digest(_ORIGINAL_PRODUCER) != PRODUCER_DIGEST:
        missing.append("viser.infra._infra._message_producer as in viser 1.1.1 (share_broadcast_encoding mirrors it)")
    if missing:
        _refuse(missing)


def _refuse(missing: list[str]) -> None:
    raise GuardHookError(
        f"viser {getattr(viser, '__version__', 'unknown')} lacks what the websocket guard hooks into (written "
        f"for viser {PINNED_VISER}): {'; '.join(missing)}"
    )


def _websockets_server(server: viser.ViserServer) -> Any:
    """The ``websockets`` Server viser runs for ``server`` (it keeps no reference to it), or None.

    The websockets Server holds viser's event loop: the one among the loop's referrers that listens on the
    server's port.
    """
    found = [
        candidate
        for candidate in gc.get_referrers(event_loop(server))
        if isinstance(candidate, websockets.asyncio.server.Server)
        and any(sock.getsockname()[1] == server.get_port() for sock in candidate.sockets)
    ]
    return found[0] if len(found) == 1 else None


def add_handshake_check(server: viser.ViserServer, check: HandshakeCheck) -> None:
    """Run ``check(connection, request)`` on every HTTP request before viser's own ``process_request``.

    A Response from ``check`` is sent instead of opening the websocket (or serving the file): nothing of
    viser runs for that connection. ``websockets`` reads ``Server.process_request`` at each handshake.
    """
    ws_server = _websockets_server(server)
    if ws_server is None:
        _refuse(["one websockets.asyncio.server.Server (with process_request) serving this port"])
    viser_http = ws_server.process_request

    def process_request(connection: Any, request: Any) -> Any:
        response = check(connection, request)
        if response is not None:
            return response
        return None if viser_http is None else viser_http(connection, request)

    ws_server.process_request = process_request


def on_connect(server: viser.ViserServer, callback: Callable[[Any], Awaitable[None]]) -> None:
    """Run ``callback(connection)`` for each new websocket, before its receive loop starts."""
    _websock(server).on_client_connect(callback)


def on_disconnect(server: viser.ViserServer, callback: Callable[[Any], Awaitable[None]]) -> None:
    """Run ``callback(connection)`` when a websocket closes (registered or not)."""
    _websock(server).on_client_disconnect(callback)


def raw_connection(server: viser.ViserServer, client_id: int) -> Any:
    """The ``websockets`` ServerConnection of a client (handshake headers, transport, recv)."""
    return _websock(server)._live_connections.get(client_id)


def wrap_recv(connection: Any, make_recv: Callable[[Recv], Recv]) -> None:
    """Replace the connection's ``recv`` (which viser's receive loop calls) by ``make_recv(original)``."""
    connection.recv = make_recv(connection.recv)


def set_max_message_size(connection: Any, max_bytes: int) -> None:
    """Refuse incoming frames over ``max_bytes`` on this connection (viser allows 50 MB for renders)."""
    # websockets reads this attribute for every frame it parses, so lowering it after the handshake holds.
    connection.protocol.max_message_size = max_bytes


def event_loop(server: viser.ViserServer) -> Any:
    """The asyncio loop that runs viser's websocket server."""
    return _websock(server)._background_event_loop


def make_wakeups_threadsafe(buffer: Any, loop: Any) -> None:
    """Give a viser message buffer (broadcast, or a client's, before its producer runs) a :class:`LoopBoundEvent`.

    Called before anything waits on the buffer's event (at install, or in the connect callback, before the
    connection's producers start), so that no waiter is left on the replaced event.
    """
    old = buffer.message_event
    new = LoopBoundEvent(loop)
    if old.is_set():
        new._set_here()  # nobody waits yet: setting it from this thread is safe
    buffer.message_event = new
    # A producer that already waits on the old event (a client that connected between viser's listen and the
    # guard's install) would wait on it forever: wake it on the loop, so that its next wait is on the new one.
    try:
        loop.call_soon_threadsafe(old.set)
    except RuntimeError:  # the loop is closed: nobody waits
        pass


def close_connections_made_before(server: viser.ViserServer) -> None:
    """Close every websocket already open: it connected before the guard existed, so it skipped the guard.

    viser listens from its constructor on, so a browser (or a script) can slip in before the guard is
    installed. viser's client reconnects by itself, and the new connection goes through the guard.
    """
    _websock(server).disconnect_all_clients()


def broadcast_buffer(server: viser.ViserServer) -> Any:
    """viser's shared (broadcast) message buffer."""
    return _websock(server).get_message_buffer()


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
    return hashlib.sha256(_source(function).encode()).hexdigest()


def share_broadcast_encoding(server: viser.ViserServer, encoder: Any) -> None:
    """Send every client the frames ``encoder`` (a :class:`app.guard.broadcast.SharedEncoder`) makes.

    viser's ``ws_handler`` looks up the module-level ``_message_producer`` once per connection; it is replaced
    (once per process) by :func:`_shared_producer`, which behaves exactly as viser's for every buffer except
    the broadcast buffer of a server passed here, whose windows it encodes through the shared encoder.
    """
    buffer = broadcast_buffer(server)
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
