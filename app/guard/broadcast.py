"""Encode each window of broadcast messages once for every client, not once per client.

viser 1.1.1 turns every window of outgoing messages into a websocket frame (``[u64 msgpack size][u64 zstd
size][zstd(msgpack)][raw binary buffers]``) separately for each connected client, on its one event-loop
thread, which shares the interpreter lock with the 1 kHz simulation. The demo broadcasts ~1,700 pose updates
a second, so with 50 clients the same messages were serialised 85,000 times a second and the simulation fell
to a real-time factor of ~0.5 (benchmarks/load.py). Clients that are caught up receive the very same windows
(the same messages, in order), so :class:`SharedEncoder` keeps the frames of the last few windows and hands
the same bytes to every client whose window holds the same messages; a message is packed once even when two
clients' windows differ (a late joiner, a slow reader). Frames keep viser's format and content; only equal
binary buffers within one frame are sent once (:func:`_deduplicate`).

Used only on the shared (broadcast) buffer, through :func:`app.guard.viser_hooks.share_broadcast_encoding`.
"""

from __future__ import annotations

import collections
import hashlib
import time
import weakref
from collections.abc import Callable, Sequence
from typing import Any

import msgspec
import zstandard

from app.guard import viser_hooks

_BINARY = object()
"""Marks a message that carries numpy buffers: re-serialised per window (its buffer indices are per frame)."""


class SharedEncoder:
    """Frames for windows of broadcast messages, shared by every client that is sent the same window.

    Runs on viser's event-loop thread only (the producers' thread); not thread-safe otherwise.

    Args:
        max_frames: Recent frames kept for other clients.
        max_bytes: Total size of the kept frames, bytes (the UR5 scene is one ~3 MB frame); a frame larger
            than a quarter of it is sent but not kept.
    """

    def __init__(self, max_frames: int = 32, max_bytes: int = 32 * 2**20) -> None:
        self.max_frames = int(max_frames)
        self.max_bytes = int(max_bytes)
        self._frames: collections.OrderedDict[tuple[int, ...], tuple[Sequence[Any], float, bytes]] = (
            collections.OrderedDict()
        )
        self._frame_bytes = 0
        # id(message) -> (weak reference to it, its packed msgpack or _BINARY); an entry leaves with its message.
        self._packed: dict[int, tuple[weakref.ref, Any]] = {}
        self._digests: dict[int, tuple[weakref.ref, bytes]] = {}  # id(numpy array) -> (weak reference, sha256)
        self._zstd = zstandard.ZstdCompressor(level=1)  # viser's level
        self.encoded = 0
        """Frames encoded so far."""
        self.shared = 0
        """Frames handed out again (encoded once, sent to another client)."""

    def frame(self, outgoing: Sequence[Any], not_before: float = 0.0) -> tuple[bytes, float]:
        """The frame for ``outgoing`` (viser messages) and its ``timestampSec``.

        Args:
            outgoing: The window, in order.
            not_before: The timestamp of the previous frame sent to this client: a kept frame that is older
                is encoded again (the browser paces playback by these stamps, which must not go backwards).
        """
        key = tuple(map(id, outgoing))  # a kept frame holds its messages, so their ids stay theirs
        kept = self._frames.get(key)
        if kept is not None and kept[1] >= not_before:
            self._frames.move_to_end(key)
            self.shared += 1
            return kept[2], kept[1]
        stamp = time.perf_counter()
        data = self._encode(outgoing, stamp)
        self.encoded += 1
        if len(data) <= self.max_bytes // 4:
            old = self._frames.pop(key, None)
            if old is not None:
                self._frame_bytes -= len(old[2])
            self._frames[key] = (tuple(outgoing), stamp, data)
            self._frame_bytes += len(data)
            while self._frames and (len(self._frames) > self.max_frames or self._frame_bytes > self.max_bytes):
                self._frame_bytes -= len(self._frames.popitem(last=False)[1][2])
        return data, stamp

    def clear(self) -> None:
        """Forget the kept frames (e.g. when the last client leaves: nobody will be sent them)."""
        self._frames.clear()
        self._frame_bytes = 0

    @property
    def kept_bytes(self) -> int:
        """Bytes held by kept frames."""
        return self._frame_bytes

    def _encode(self, outgoing: Sequence[Any], stamp: float) -> bytes:
        binary_buffers: list[memoryview] = []
        messages = [self._packed_or_dict(message, binary_buffers) for message in outgoing]
        binary_buffers = _deduplicate(messages, binary_buffers, self._digest)
        inner = msgspec.msgpack.encode(
            {
                "messages": messages,
                "timestampSec": stamp,
                "binaryBufferLengths": tuple(b.nbytes for b in binary_buffers),
            }
        )
        compressed = self._zstd.compress(inner)
        parts: list[bytes | memoryview] = [
            len(inner).to_bytes(8, "little"),
            len(compressed).to_bytes(8, "little"),
            compressed,
        ]
        viser_hooks.append_aligned_buffers(parts, binary_buffers, 16 + len(compressed))
        return b"".join(parts)

    def _packed_or_dict(self, message: Any, binary_buffers: list[memoryview]) -> Any:
        """The message packed once (``msgspec.Raw``), or its dict when it carries binary buffers."""
        entry = self._packed.get(id(message))
        if entry is not None and entry[0]() is message:
            if entry[1] is not _BINARY:
                return entry[1]
            return message.as_serializable_dict(binary_buffers)
        start = len(binary_buffers)
        as_dict = message.as_serializable_dict(binary_buffers)
        if len(binary_buffers) > start:
            self._remember(self._packed, message, _BINARY)
            return as_dict
        packed = msgspec.Raw(msgspec.msgpack.encode(as_dict))  # the same bytes inside any frame
        self._remember(self._packed, message, packed)
        return packed

    def _remember(self, table: dict, obj: Any, value: Any) -> None:
        """Keep ``value`` for ``obj`` in ``table`` while ``obj`` lives (objects without weak references: not kept)."""
        key = id(obj)
        try:
            ref = weakref.ref(obj, lambda r, key=key: self._forget(table, key, r))
        except TypeError:
            return
        table[key] = (ref, value)

    @staticmethod
    def _forget(table: dict, key: int, ref: weakref.ref) -> None:
        entry = table.get(key)
        if entry is not None and entry[0] is ref:
            del table[key]

    def _digest(self, buffer: memoryview) -> bytes:
        """sha256 of a binary buffer, computed once per numpy array (a mesh is hashed once, not per client)."""
        owner = buffer.obj
        entry = self._digests.get(id(owner))
        if entry is not None and entry[0]() is owner:
            return entry[1]
        digest = hashlib.sha256(buffer).digest()
        self._remember(self._digests, owner, digest)  # not weak-referenceable: hashed again next time
        return digest


def _deduplicate(
    messages: list[Any], binary_buffers: list[memoryview], digest: Callable[[memoryview], bytes]
) -> list[memoryview]:
    """Send each distinct binary buffer of a frame once; placeholders of equal buffers share its index.

    The ghost arms are the main arm's meshes in other colours: their vertex and face arrays are equal byte for
    byte, and the three ghosts' meshes travel in one frame of the initial scene (3 x 1.9 MB for a UR5). viser's
    browser client turns every placeholder into a typed-array view of the frame at the buffer's offset
    (``replaceBinaryPlaceholders`` in its ``BinaryMessageDecode.ts``), so two placeholders may name one buffer;
    viser's own recordings (``StateSerializer.serialize``) deduplicate the same way. Only buffers whose size
    occurs more than once are hashed.
    """
    sizes = collections.Counter(b.nbytes for b in binary_buffers)
    if all(count == 1 for count in sizes.values()):
        return binary_buffers
    unique: list[memoryview] = []
    remap: list[int] = []
    index_of: dict[tuple[int, bytes], int] = {}
    for buffer in binary_buffers:
        if sizes[buffer.nbytes] == 1:
            remap.append(len(unique))
            unique.append(buffer)
            continue
        key = (buffer.nbytes, digest(buffer))
        if key not in index_of:
            index_of[key] = len(unique)
            unique.append(buffer)
        remap.append(index_of[key])
    if len(unique) == len(binary_buffers):
        return binary_buffers
    for message in messages:
        if isinstance(message, dict):  # packed messages (msgspec.Raw) carry no binary buffer
            viser_hooks.remap_binary_placeholders(message, remap)
    return unique
