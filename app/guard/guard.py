"""``install_guard(server)``: what a browser may do to the demo, enforced at viser's websocket.

The guard sits between the network and viser 1.1.1: it refuses handshakes from foreign pages, malformed ones
and those beyond capacity in the HTTP handshake (no websocket opens: :mod:`app.guard.admission`), drops
every incoming message that is malformed or not allowed (before viser decodes it), answers a dropped widget
value or gizmo pose with the one in force, rate-limits chosen widgets per peer address, and drops clients
that stop reading or never send the camera message a browser sends first. See docs/app.md, "Security
model".
"""

from __future__ import annotations

import asyncio
import ctypes
import ctypes.util
import dataclasses
import http
import logging
import threading
import time
from collections.abc import Sequence
from typing import Any

import viser

from app.guard import viser_hooks
from app.guard.admission import Admission, AdmissionLimits, Refusal, peer_host
from app.guard.broadcast import SharedEncoder
from app.guard.elastic_executor import ElasticExecutor
from app.guard.inbound import ClientState, DroppedMessageError, InboundFilter, InboundLimits
from app.guard.origin import OriginPolicy
from app.guard.token_bucket import Clock, KeyedBuckets, RateLimit

logger = logging.getLogger("app.guard")

POLICY_CLOSE_CODE = 1008
"""Websocket close code "policy violation": a client that never registered."""


@dataclasses.dataclass(frozen=True)
class GuardLimits:
    """The guard's bounds (defaults fit the demo on a 2-core machine; see the load section of docs/app.md).

    Attributes:
        inbound: What one browser may send.
        admission: Websocket slots (total, loopback reserve, per remote address).
        max_message_bytes: Largest incoming frame, bytes.
        stall_timeout: Seconds a client may leave sent data unread before it is dropped.
        max_unsent_bytes: Unsent bytes queued for one client before it is dropped, bytes.
        register_grace: Seconds a websocket may stay open without sending the camera message a browser
            sends first (a program that holds slots without being a viewer is closed).
        log_interval: Seconds between two log lines about the same client and reason.
    """

    inbound: InboundLimits = dataclasses.field(default_factory=InboundLimits)
    admission: AdmissionLimits = dataclasses.field(default_factory=AdmissionLimits)
    max_message_bytes: int = 2**20  # bytes
    stall_timeout: float = 15.0  # s
    max_unsent_bytes: int = 64 * 2**20  # bytes
    register_grace: float = 60.0  # s (a loaded machine's browser may take tens of seconds to its first frame)
    log_interval: float = 60.0  # s


class Guard:
    """The installed guard of one viser server; build it with :func:`install_guard`.

    Args:
        server: A started viser server with no client yet.
        origins: Which pages may connect.
        limits: Bounds.
        clock: Monotonic seconds (tests inject one to drive the rate limits).
    """

    def __init__(self, server: viser.ViserServer, origins: OriginPolicy, limits: GuardLimits, clock: Clock):
        self.server = server
        self.origins = origins
        self.limits = limits
        self._clock = clock
        self._clients: dict[int, ClientState] = {}
        self._widget_limits: dict[str, KeyedBuckets] = {}
        self._budgets: dict[str, KeyedBuckets] = {}
        """Named budgets (``rate_limit(..., budget=)``), shared by the widgets of one classroom seat's views."""
        self._notices = KeyedBuckets(RateLimit(per_second=0.2, burst=1.0), clock)
        self._logged: dict[tuple, float] = {}
        self._lock = threading.Lock()
        self.dropped: dict[str, int] = {}
        """Messages dropped so far, by kind (``malformed``, ``widget``, ``pose``, ``share``, ...)."""
        self.refused: dict[str, int] = {}
        """Connections refused or closed so far, by reason (``origin``, ``malformed``, ``capacity``, ``address``,
        ``unregistered``, ``stalled``)."""
        self.admission = Admission(origins, limits.admission)
        self.inbound = InboundFilter(server, limits.inbound, clock, self._widget_limits, self._notify_rate_limited)
        self._trim = _malloc_trim()
        self._watchdog: Any = None
        self.encoder = SharedEncoder()
        """Encodes each broadcast window once for all clients (see :mod:`app.guard.broadcast`)."""
        self.executor = ElasticExecutor()
        """Runs viser's callbacks; its idle threads end (see :mod:`app.guard.elastic_executor`)."""

    # -- public API ------------------------------------------------------------------------------------------

    def rate_limit(self, handle: Any, *, per_second: float, burst: float = 1.0, budget: str | None = None) -> None:
        """Let each peer address use ``handle`` (a button, dropdown, ...) at most ``per_second`` times a second.

        The budget is the address's, not the connection's: reconnecting (or opening 40 websockets) gives no
        fresh one. Updates beyond the limit are dropped before viser sees them; the client is shown a notice
        and the value in force (e.g. 30 CSV exports or 20 robot switches in 2 s become ``burst`` + the
        sustained rate).

        Args:
            budget: A name the budget is kept under: the widgets limited under one name share it, per
                address (a classroom seat's views: a reload's new widgets find the budget its old ones spent).
                None: the widget's own. The rate and burst are the first registration's.

        Raises:
            GuardConfigError: ``per_second`` or ``burst`` is not a finite positive number.
        """
        limit = RateLimit(per_second=per_second, burst=burst)
        with self._lock:
            if budget is None:
                buckets = KeyedBuckets(limit, self._clock)
            else:
                buckets = self._budgets.setdefault(budget, KeyedBuckets(limit, self._clock))
            self._widget_limits[viser_hooks.gui_uuid(handle)] = buckets

    def unlimit(self, handle: Any) -> None:
        """Forget ``handle``'s limit (its view is gone); a named budget it shared stays."""
        with self._lock:
            self._widget_limits.pop(viser_hooks.gui_uuid(handle), None)

    def forget_budgets(self, prefix: str) -> None:
        """Forget the named budgets that start with ``prefix`` (a classroom seat that was freed)."""
        with self._lock:
            for name in [n for n in self._budgets if n.startswith(prefix)]:
                del self._budgets[name]

    @property
    def client_count(self) -> int:
        """Websockets the guard is serving now."""
        return len(self._clients)

    # -- connection lifecycle (viser's event loop) -----------------------------------------------------------

    def _check_handshake(self, connection: Any, request: Any) -> Any:
        """viser's ``process_request``, first: a refused handshake gets an HTTP error, and no websocket opens."""
        try:
            upgrade = any("websocket" in value.lower() for value in request.headers.get_all("Upgrade"))
            refusal = self.admission.decide(connection, request) if upgrade else None
        except Exception as exc:  # anything unreadable in a request an attacker wrote: refuse, never a traceback
            line = f"refused an unreadable handshake ({exc!r:.100})"
            refusal = Refusal("malformed", http.HTTPStatus.BAD_REQUEST, line)
        if refusal is None:
            return None
        self._count(self.refused, refusal.kind)
        self._log((refusal.kind, peer_host(connection)), refusal.line)
        return connection.respond(refusal.status, f"{refusal.status.phrase}: see the server's log\n")

    async def _on_connect(self, connection: Any) -> None:
        client_id = connection.client_id
        raw = viser_hooks.raw_connection(self.server, client_id)
        if raw is None:  # closed during the handshake
            return
        # The connection's producers and receive loop start after the connect callbacks: everything below is
        # in place before viser reads a message or sends a frame.
        viser_hooks.make_wakeups_threadsafe(connection.get_message_buffer(), asyncio.get_running_loop())
        state = ClientState(client_id, connection, peer=peer_host(raw), since=self._clock())
        self._clients[client_id] = state
        viser_hooks.set_max_message_size(raw, self.limits.max_message_bytes)
        viser_hooks.wrap_recv(raw, lambda recv: self._guarded_recv(state, recv))
        if self._watchdog is None:
            self._watchdog = asyncio.get_running_loop().create_task(self._watch_clients())

    async def _on_disconnect(self, connection: Any) -> None:
        state = self._clients.pop(connection.client_id, None)
        if state is None:
            return
        if not self._clients and self._watchdog is not None:
            self._watchdog.cancel()
            self._watchdog = None
        self.inbound.forget(state.client_id)
        self._notices.forget_where(lambda key: key[0] == state.client_id)
        if not self._clients:
            self.encoder.clear()  # first, so that the trim can give the freed frames back
            if self._trim is not None:
                # The scene each client downloaded went through several multi-MB buffers; glibc keeps freed
                # memory mapped, so without this the server's RSS stays at the high-water mark of the last burst.
                self._trim(0)

    def _guarded_recv(self, state: ClientState, recv: viser_hooks.Recv) -> viser_hooks.Recv:
        async def guarded() -> Any:
            while True:
                raw = await recv()
                try:
                    return self.inbound.check(state, raw)
                except DroppedMessageError as drop:
                    self._count(self.dropped, drop.kind)
                    self._log((drop.kind, state.client_id), f"client {state.client_id}: dropped {drop.reason}")

        return guarded

    async def _watch_clients(self) -> None:
        """Drop clients that stop reading (a stalled tab must not hold server memory forever) or that never
        register (a program holding slots)."""
        unsent_since: dict[int, tuple[int, float]] = {}
        while True:
            await asyncio.sleep(1.0)
            self.check_clients(unsent_since)

    def check_clients(self, unsent_since: dict[int, tuple[int, float]]) -> None:
        """One pass of the watchdog (every second, on viser's loop), at ``clock()`` now."""
        now = self._clock()
        for client_id, state in list(self._clients.items()):
            raw = viser_hooks.raw_connection(self.server, client_id)
            if raw is None:
                continue
            if not state.registered and now - state.since > self.limits.register_grace:
                self._count(self.refused, "unregistered")
                self._log(("unregistered", state.peer), f"client {client_id}: closed, no camera message in time")
                state.registered = True  # closed once
                asyncio.get_running_loop().create_task(raw.close(POLICY_CLOSE_CODE, "no camera message"))
                continue
            unsent = raw.transport.get_write_buffer_size() if raw.transport else 0
            if unsent == 0:
                unsent_since.pop(client_id, None)
                continue
            previous = unsent_since.get(client_id)
            if previous is None or unsent < previous[0]:  # draining: the client reads
                unsent_since[client_id] = (unsent, now)
                continue
            if unsent > self.limits.max_unsent_bytes or now - previous[1] > self.limits.stall_timeout:
                self._count(self.refused, "stalled")
                self._log(("stalled", client_id), f"client {client_id}: dropped, {unsent} bytes left unread")
                unsent_since.pop(client_id, None)
                raw.transport.abort()
        for client_id in [c for c in unsent_since if c not in self._clients]:
            del unsent_since[client_id]

    # -- notices and logs ------------------------------------------------------------------------------------

    def _notify_rate_limited(self, client_id: int, handle: Any) -> None:
        if not self._notices.take((client_id, handle.label)):
            return
        client = self.server.get_clients().get(client_id)
        if client is not None:
            client.add_notification(
                "Slow down",
                f"{handle.label!r} was used too often; the extra requests were ignored.",
                auto_close_seconds=4.0,
                color="yellow",
            )

    def _count(self, counter: dict[str, int], key: str) -> None:
        with self._lock:
            counter[key] = counter.get(key, 0) + 1

    def _log(self, key: tuple, line: str) -> None:
        """Log ``line`` unless a line with the same key was logged within ``log_interval``."""
        now = self._clock()
        with self._lock:
            last = self._logged.get(key)
            if last is not None and now - last < self.limits.log_interval:
                return
            if len(self._logged) > 4096:  # many distinct offenders: forget the old ones
                self._logged.clear()
            self._logged[key] = now
        logger.warning("%s", line)


def install_guard(
    server: viser.ViserServer,
    *,
    allowed_origins: Sequence[str] = (),
    limits: GuardLimits | None = None,
    clock: Clock = time.monotonic,
) -> Guard:
    """Guard ``server``'s websocket; call right after creating it, before any browser connects.

    Widgets and gizmos created later are guarded too (the guard looks each one up when a message arrives).

    Args:
        server: The viser server.
        allowed_origins: Pages beside the server's own that may connect, e.g. ``("http://10.0.0.5:8080",)``.
        limits: Bounds (defaults: :class:`GuardLimits`).
        clock: Monotonic seconds.

    Returns:
        The guard (for ``rate_limit`` and its counters).

    Raises:
        GuardConfigError: an allowed origin is not ``scheme://host[:port]``.
        GuardHookError: viser is not the version the guard hooks into.
    """
    viser_hooks.check_hook_points(server)
    policy = OriginPolicy(server.get_host(), server.get_port(), allowed_origins)
    guard = Guard(server, policy, limits or GuardLimits(), clock)
    viser_hooks.add_handshake_check(server, guard._check_handshake)
    viser_hooks.make_wakeups_threadsafe(viser_hooks.broadcast_buffer(server), viser_hooks.event_loop(server))
    viser_hooks.on_connect(server, guard._on_connect)
    viser_hooks.on_disconnect(server, guard._on_disconnect)
    viser_hooks.share_broadcast_encoding(server, guard.encoder)
    viser_hooks.replace_thread_executor(server, guard.executor)
    viser_hooks.close_connections_made_before(server)
    return guard


def _malloc_trim() -> Any:
    """glibc's ``malloc_trim`` (returns freed heap memory to the system), or None elsewhere."""
    name = ctypes.util.find_library("c")
    try:
        return ctypes.CDLL(name).malloc_trim if name else None
    except (OSError, AttributeError):
        return None
