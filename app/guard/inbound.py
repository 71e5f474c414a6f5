"""The decision on each message a browser sends: forward it to viser (possibly trimmed), or drop it.

Runs on viser's event loop thread, inside the connection's ``recv()``, so viser never decodes a message the
guard did not pass. Every drop is logged (at most one line per client and reason per ``log_interval``); a
dropped widget value or gizmo pose is answered with the value in force, so the sender's view snaps back.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import msgspec
import viser

from app.guard import viser_hooks
from app.guard.errors import GuardError
from app.guard.schema import MalformedMessageError, check_message
from app.guard.token_bucket import Clock, KeyedBuckets, RateLimit
from app.guard.widgets import MAX_TEXT_LENGTH, RejectedValueError, check_widget_value

CLIENT_MESSAGES = frozenset(
    {
        "ViewerCameraMessage",
        "GuiUpdateMessage",
        "GuiButtonHoldMessage",
        "GuiFormSubmitMessage",
        "GuiFormDirtyMessage",
        "TransformControlsUpdateMessage",
        "TransformControlsDragStartMessage",
        "TransformControlsDragEndMessage",
        "SceneNodeClickMessage",
        "SceneNodeDragMessage",
        "ScenePointerMessage",
        "FileTransferStartUpload",
        "FileTransferPart",
        "CommandTriggerMessage",
        "GetRenderResponseMessage",
        "LocalStorageGetItemResponseMessage",
        "ShareUrlRequest",
        "ShareUrlDisconnect",
    }
)
"""The message types viser 1.1.1's browser client sends (its ``WebsocketMessages.ts`` senders)."""

REFUSED_MESSAGES = frozenset({"ShareUrlRequest", "ShareUrlDisconnect"})
"""Never from a browser: sharing the demo on the internet is the command line's decision (``--host``)."""

BEFORE_HANDSHAKE = frozenset({"ViewerCameraMessage", "LocalStorageGetItemResponseMessage"})
"""What a client may send before its first camera message completes the handshake."""

SMALL_MESSAGE_BYTES = 4096
"""Largest encoded camera message, gizmo pose or non-text widget value (each is ~100-300 bytes)."""
LARGE_MESSAGES = frozenset({"FileTransferPart", "GetRenderResponseMessage"})
"""Messages that carry bulk bytes (an upload's parts, a render): only the frame size limit applies."""


class _Envelope(msgspec.Struct):
    """The part of a message read before anything else: decoded by msgspec in C, the other fields skipped."""

    type: str
    uuid: Any = None


@dataclasses.dataclass(frozen=True)
class InboundLimits:
    """Bounds on what one browser may send.

    Attributes:
        max_text_length: Characters a text field accepts.
        max_position: Largest gizmo coordinate accepted, metres.
        quaternion_tolerance: Allowed ``| |q| - 1 |`` of a gizmo orientation.
        max_upload_bytes: Largest file an upload button accepts, bytes.
        messages: Per-client rate of incoming messages (a browser sends ~60/s while dragging).
    """

    max_text_length: int = MAX_TEXT_LENGTH
    max_position: float = 1.0e3  # m
    quaternion_tolerance: float = 1.0e-3
    max_upload_bytes: int = 8 * 2**20  # bytes
    messages: RateLimit = dataclasses.field(default_factory=lambda: RateLimit(per_second=500.0, burst=1000.0))


@dataclasses.dataclass
class ClientState:
    """What the guard knows of one websocket."""

    client_id: int
    connection: Any
    """viser's per-client connection (queue_message sends to this client only)."""
    peer: str = ""
    """The peer's IP address (rate limits of widgets are per address)."""
    since: float = 0.0
    """When the websocket opened (the guard's clock), for the registration grace."""
    registered: bool = False
    """The client sent a well-formed camera message (what the real browser does first)."""


class DroppedMessageError(GuardError, ValueError):
    """A message is dropped; ``reason`` is the log line's reason, ``kind`` groups the rate limit of the log."""

    def __init__(self, kind: str, reason: str):
        super().__init__(reason)
        self.kind = kind
        self.reason = reason


class InboundFilter:
    """Check one client message; see the module docstring.

    Args:
        server: The viser server whose widgets and gizmos give the valid values.
        limits: Bounds.
        clock: Monotonic seconds (for the rate limits).
        widget_limits: Per-widget rate limits, uuid -> buckets keyed by client id (see ``Guard.rate_limit``).
        on_rate_limited: Called with ``(client_id, handle)`` when a widget's limit drops an update.
    """

    def __init__(self, server: viser.ViserServer, limits: InboundLimits, clock: Clock, widget_limits, on_rate_limited):
        self._server = server
        self.limits = limits
        self._messages = KeyedBuckets(limits.messages, clock)
        self._widget_limits = widget_limits
        self._on_rate_limited = on_rate_limited

    def forget(self, client_id: int) -> None:
        """A client left: drop its message bucket."""
        self._messages.forget(client_id)

    def check(self, state: ClientState, raw: Any) -> bytes:
        """Return the bytes viser should see for ``raw`` (itself, or a trimmed re-encoding).

        Raises:
            DroppedMessageError: the message must not reach viser.
        """
        if not self._messages.take(state.client_id):
            raise DroppedMessageError("flood", f"more than {self.limits.messages.per_second:g} messages/s")
        if not isinstance(raw, bytes):
            raise DroppedMessageError("malformed", "a text frame (viser speaks binary msgpack)")
        # Cheap checks first, in C: the type, the sender's registration and the size the type (or the widget)
        # allows; only then the element-by-element walk of the fields (a 1 MB list took 0.7-2 s of Python).
        try:
            envelope = msgspec.msgpack.decode(raw, type=_Envelope)
        except (msgspec.DecodeError, ValueError, RecursionError) as exc:
            raise DroppedMessageError("malformed", f"not a msgpack map with a string 'type' ({exc})"[:200]) from None
        type_name = envelope.type
        message_cls = viser_hooks.message_class(type_name) if type_name in CLIENT_MESSAGES else None
        if message_cls is None:
            raise DroppedMessageError("malformed", f"unexpected message type {type_name[:60]!r}")
        if type_name not in BEFORE_HANDSHAKE and not state.registered:
            raise DroppedMessageError("unregistered", f"{type_name} before the client's first camera message")
        self._check_size(state, type_name, envelope, len(raw))
        try:
            mapping = msgspec.msgpack.decode(raw)
        except (msgspec.DecodeError, ValueError, RecursionError) as exc:
            raise DroppedMessageError("malformed", f"not msgpack ({exc})") from None
        del mapping["type"]
        try:
            check_message(mapping, message_cls)
        except (MalformedMessageError, RecursionError) as exc:
            self._answer_malformed(state, type_name, mapping)
            raise DroppedMessageError("malformed", f"{type_name}: {exc}") from None
        if type_name in REFUSED_MESSAGES:
            raise DroppedMessageError("share", f"{type_name} refused (sharing is decided on the command line)")
        if type_name == "ViewerCameraMessage":
            state.registered = True
        if type_name == "GuiUpdateMessage":
            return self._check_gui_update(state, mapping, raw)
        if type_name == "TransformControlsUpdateMessage":
            self._check_pose(state, mapping)
        elif type_name == "FileTransferStartUpload":
            self._check_upload(state, mapping)
        return raw

    def _check_size(self, state: ClientState, type_name: str, envelope: _Envelope, size: int) -> None:
        """Drop a message larger than its type (or, for a widget update, the widget) can need."""
        if type_name in LARGE_MESSAGES:
            return
        limit = SMALL_MESSAGE_BYTES
        if type_name == "GuiUpdateMessage":
            uuid = envelope.uuid
            found = isinstance(uuid, str)
            handle = viser_hooks.input_handle(self._server, self._client(state), uuid) if found else None
            if isinstance(handle, viser.GuiTextHandle):  # UTF-8: at most 4 bytes a character
                limit += 4 * self.limits.max_text_length
        if size > limit:
            raise DroppedMessageError("size", f"{type_name} of {size} bytes (at most {limit} for it)")

    def _answer_malformed(self, state: ClientState, type_name: str, mapping: dict[str, Any]) -> None:
        """A malformed value or pose for a known widget or gizmo still gets the value in force back."""
        if not state.registered:
            return
        if type_name == "GuiUpdateMessage" and isinstance(mapping.get("uuid"), str):
            self._echo_value(state, mapping["uuid"])
        elif type_name == "TransformControlsUpdateMessage" and isinstance(mapping.get("name"), str):
            owner = mapping.get("owner", "")
            self._echo_pose(state, mapping["name"], owner if isinstance(owner, str) else "")

    def _client(self, state: ClientState) -> Any:
        return self._server.get_clients().get(state.client_id)

    def _echo_value(self, state: ClientState, uuid: str) -> None:
        handle = viser_hooks.input_handle(self._server, self._client(state), uuid)
        if handle is not None and not isinstance(handle, (viser.GuiButtonHandle, viser.GuiUploadButtonHandle)):
            viser_hooks.send_gui_value(state.connection, uuid, handle.value)

    def _echo_pose(self, state: ClientState, name: str, owner: str) -> None:
        handle = viser_hooks.transform_controls_handle(self._server, self._client(state), name, owner)
        if handle is not None:
            viser_hooks.send_pose(state.connection, name, owner, handle.position, handle.wxyz)

    def _check_gui_update(self, state: ClientState, mapping: dict[str, Any], raw: bytes) -> bytes:
        uuid, updates = mapping["uuid"], mapping["updates"]
        handle = viser_hooks.input_handle(self._server, self._client(state), uuid)
        if handle is None:
            raise DroppedMessageError("widget", f"update for unknown widget {uuid[:40]!r}")
        if "value" not in updates:
            raise DroppedMessageError(
                "widget", f"update of {sorted(updates)[:5]} (only 'value' may come from a browser)"
            )
        try:
            check_widget_value(handle, updates["value"], self.limits.max_text_length)
        except RejectedValueError as exc:
            self._echo_value(state, uuid)
            raise DroppedMessageError("widget", str(exc)) from None
        buckets = self._widget_limits.get(uuid)
        if buckets is not None and not buckets.take(state.peer):
            self._echo_value(state, uuid)
            self._on_rate_limited(state.client_id, handle)
            raise DroppedMessageError(
                "rate", f"widget {handle.label!r} used faster than {buckets.limit.per_second:g}/s"
            )
        if len(updates) == 1:
            return raw
        # Anything beside "value" would be written into viser's state of the widget (its callbacks, its
        # removed flag) for every viewer: forward the value alone.
        return msgspec.msgpack.encode(
            {"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": updates["value"]}}
        )

    def _check_pose(self, state: ClientState, mapping: dict[str, Any]) -> None:
        position, wxyz = mapping["position"], mapping["wxyz"]
        problem = None
        if any(abs(x) > self.limits.max_position for x in position):
            problem = f"position {position} beyond ±{self.limits.max_position:g} m"
        elif abs(math.sqrt(sum(q * q for q in wxyz)) - 1.0) > self.limits.quaternion_tolerance:
            problem = f"orientation {wxyz} is not a unit quaternion"
        if problem is not None:
            self._echo_pose(state, mapping["name"], mapping.get("owner", ""))
            raise DroppedMessageError("pose", f"gizmo {mapping['name'][:40]!r}: {problem}")

    def _check_upload(self, state: ClientState, mapping: dict[str, Any]) -> None:
        handle = viser_hooks.input_handle(self._server, self._client(state), mapping["source_component_uuid"])
        if not isinstance(handle, viser.GuiUploadButtonHandle) or handle.disabled or not handle.visible:
            raise DroppedMessageError("upload", "upload to something that is not an enabled upload button")
        size, parts = mapping["size_bytes"], mapping["part_count"]
        if not (0 <= size <= self.limits.max_upload_bytes and 0 <= parts <= size):
            raise DroppedMessageError(
                "upload", f"upload of {size} bytes in {parts} parts (limit {self.limits.max_upload_bytes})"
            )
