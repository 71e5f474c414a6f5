"""The simulation thread: the only writer of the session, paced to a clock, publishing frames.

A :class:`Runner` owns a :class:`app.session.session.Session` and

* queues commands from any thread (:meth:`Runner.submit` returns a ticket; a flood of gizmo drags is
  coalesced to the latest) and applies them between two steps, in order;
* runs the steps due by its :class:`app.session.pacing.Pacer` (catching up after a late wake-up, dropping
  debt beyond ``max_lag``), then publishes an immutable :class:`app.session.frame.Frame` that readers take
  as ``runner.frame`` without locking;
* loads robots and cases on a :class:`app.session.loader.BackgroundLoader`, so stepping never waits for a
  file;
* never dies: a failing step pauses the run with the message (Reset recovers), a rejected command only
  sets the notice, and anything unexpected is logged and shown as an error.

Tests drive it synchronously with :meth:`Runner.process_pending`, :meth:`Runner.advance`,
:meth:`Runner.tick` (one iteration of the thread's loop against an injected clock) and
:meth:`Runner.settle` (wait for background loads); :meth:`Runner.start` / :meth:`Runner.stop` run the thread.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

import fi_core as fc
from app.session import command_table, rest
from app.session import commands as cmd
from app.session.arms import GHOST_METHODS
from app.session.frame import Frame, FrameBuilder
from app.session.loader import BackgroundLoader, Loaded
from app.session.pacing import Clock, Pacer, RateMeter
from app.session.session import Session

logger = logging.getLogger(__name__)

IDLE_PERIOD = 0.5
"""Wall seconds between wake-ups of the thread while the session is idle (nobody connected) or resting."""


def default_robot_choices(model: Any, source: tuple[str, str | None]) -> dict[str, tuple[str, str | None]]:
    """The bundled robots, and the model's own URDF first when it is not one of them."""
    import robots

    choices: dict[str, tuple[str, str | None]] = {name: (name, None) for name in robots.available()}
    if source not in choices.values():
        choices = {f"{model.name} (your URDF)": source, **choices}
    return choices


class Runner:
    """The session and the thread that runs it.

    Args:
        model: The robot at start (a ``robots.RobotModel``).
        dt: Simulation step, s.
        params: Initial parameters of the main arm.
        ghosts: Ghost methods enabled at start.
        load_model: ``(source, ee_link) -> model`` (default ``robots.shared`` for a bundled robot, else
            ``robots.load``).
        history_seconds: Seconds of history kept for the CSV export.
        record_every: One history row every this many steps (10 -> 100 Hz at dt = 1 ms).
        batch_period: Wall-clock seconds between wake-ups of the thread.
        max_lag: Largest simulation debt kept, s.
        model_source: ``(name or URDF path, ee_link)`` the model was loaded from (default its name).
        robot_choices: Robot dropdown label -> source (default: bundled robots, plus ``model_source``).
        clock: The wall clock (seconds); tests inject a fake one.
        sweep_cluster: Where the gain map runs its tiles (``app.sweep.cluster.ClusterSpec``; None: in its
            worker process).
    """

    def __init__(
        self,
        model: Any,
        *,
        dt: float = 1e-3,
        params: fc.SimulationParams | None = None,
        ghosts: tuple[str, ...] = GHOST_METHODS,
        load_model: Callable[[str, str | None], Any] | None = None,
        history_seconds: float = 120.0,
        record_every: int = 10,
        batch_period: float = 0.004,
        max_lag: float = 0.1,
        model_source: tuple[str, str | None] | None = None,
        robot_choices: Mapping[str, tuple[str, str | None]] | None = None,
        clock: Clock = time.perf_counter,
        sweep_cluster: Any = None,
    ) -> None:
        source = model_source or (model.name, None)
        self._clock = clock
        self._lock = threading.RLock()  # held while the session changes
        self._queue: list[tuple[int, Any]] = []
        self._queue_lock = threading.Lock()
        self._tickets = 0
        self._applied = 0
        self._wake = threading.Event()
        self.published = threading.Event()
        """Set with every new frame: the render thread sleeps on it instead of polling (a drag shows at once)."""
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._loader = BackgroundLoader(self._post)
        self._session = Session(
            model,
            dt=dt,
            params=params,
            ghosts=tuple(ghosts),
            robot_choices=robot_choices or default_robot_choices(model, source),
            model_source=source,
            load_model=load_model,
            request_load=self._loader.request,
            history_seconds=history_seconds,
            record_period=float(dt) * max(1, int(record_every)),
            sweep_cluster=sweep_cluster,
        )
        self.dt = self._session.dt
        self._batch_period = float(batch_period)
        self._pacer = Pacer(self.dt, max_lag, clock())
        self._rate = RateMeter(clock())
        self._rest_checked = clock()
        self._builder = FrameBuilder()
        self._seq = 0
        self.frame: Frame
        self._publish()

    # ------------------------------------------------------------------ reading (tests, wiring)
    @property
    def session(self) -> Session:
        """The state machine. Read it only while the thread is stopped (tests), or hold :attr:`lock`."""
        return self._session

    @property
    def lock(self) -> threading.RLock:
        return self._lock

    @property
    def model(self) -> Any:
        """The robot running now (for the command line's messages)."""
        return self._session.model

    @property
    def target_sources(self) -> tuple[str, ...]:
        """Valid names for ``SetTargetSource``: "drag", the trajectories, the paper's cases."""
        return tuple(name for _, name in self.frame.target_sources)

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def set_robot_choices(self, choices: Mapping[str, tuple[str, str | None]]) -> None:
        """Wiring: the robots the Robot dropdown offers (label -> source known at start-up)."""
        with self._lock:
            s = self._session
            s.robot_choices = dict(choices)
            current = next((k for k, v in s.robot_choices.items() if v == (s.model.name, None)), None)
            if s.robot_label not in s.robot_choices:
                s.robot_label = current or next(iter(s.robot_choices))
            self._builder = FrameBuilder()
            self._publish()

    # ------------------------------------------------------------------ commands
    def submit(self, command: Any) -> int:
        """Queue a command (thread-safe; returns at once) and return its ticket (increasing).

        A gizmo drag (``commands.COALESCE``) replaces the pending one of its kind.
        """
        with self._queue_lock:
            if isinstance(command, cmd.COALESCE):
                self._queue = [(t, c) for t, c in self._queue if type(c) is not type(command)]
            self._tickets += 1
            self._queue.append((self._tickets, command))
            ticket = self._tickets
        self._wake.set()
        return ticket

    def _post(self, loaded: Loaded) -> None:
        """The loader's results join the queue (no ticket: no view is waiting for them)."""
        with self._queue_lock:
            self._queue.append((0, loaded))
        self._wake.set()

    def _drain(self) -> bool:
        """Apply the queued commands; True if there were any."""
        with self._queue_lock:
            pending, self._queue = self._queue, []
        for ticket, command in pending:
            command_table.apply(self._session, command)
            self._applied = max(self._applied, ticket)
        return bool(pending)

    # ------------------------------------------------------------------ synchronous driving (tests)
    def process_pending(self) -> Frame:
        """Apply every queued command now, in the calling thread, and publish a frame."""
        with self._lock:
            self._drain()
            self._publish()
            return self.frame

    def advance(self, steps: int = 1) -> Frame:
        """Apply pending commands, then run ``steps`` steps now if playing (commands submitted meanwhile are
        applied between steps, as in the thread)."""
        with self._lock:
            self._drain()
            for _ in range(int(steps)):
                if not self._session.playing:
                    break
                self._session.step()
                if self._queue:
                    self._drain()
            self._publish()
            return self.frame

    def settle(self, timeout: float = 60.0) -> Frame:
        """Apply pending commands, wait (at most ``timeout`` s) for the background loads they started, then
        apply what the loads delivered."""
        self.process_pending()
        self._loader.wait_idle(timeout)
        return self.process_pending()

    def tick(self) -> int:
        """One iteration of the thread's loop: apply commands, run the steps due by the clock, publish.

        Returns the number of steps run. Stops early (keeping the capped debt) when the steps take longer
        than two batch periods of the clock, so that frames keep coming on a slow machine.
        """
        s = self._session
        with self._lock:
            was_resting = s.resting
            commanded = self._drain()
        now = self._clock()
        if commanded:  # the next rest check comes after the change has had time to show in the history
            self._rest_checked = now
            if was_resting:  # woken (every command does, command_table.apply): nothing is owed for the rest
                self._pacer.due(now, 0.0, False)
        active = s.playing and not s.idle and not s.resting  # idle or resting: owes nothing, no jump on waking
        due = self._pacer.due(now, s.time_scale, active)
        ran = 0
        while ran < due and not self._stop.is_set():
            with self._lock:
                if self._queue:
                    self._drain()
                if not s.playing:
                    break
                s.step()
            ran += 1
            if self._clock() - now > 2 * self._batch_period:
                break
        self._pacer.paid(ran)
        with self._lock:
            rested = s.resting
            if active and now - self._rest_checked >= rest.REST_CHECK:
                self._rest_checked = now
                s.rest(rest.at_rest(s))  # nothing moves: no steps and no frames until a command arrives
            if ran or commanded or not (rested and s.resting):  # one frame says it rests, then none
                self._publish()
        return ran

    # ------------------------------------------------------------------ the thread
    def start(self) -> None:
        """Start the simulation thread (idempotent)."""
        if self.running:
            return
        self._stop.clear()
        self._pacer.due(self._clock(), 0.0, False)  # nothing is owed for the time before start
        self._thread = threading.Thread(target=self._run, name="fi-demo-simulation", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the thread and wait for it (at most ``timeout`` s); a background load is left to finish."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout)
            if self._thread.is_alive():
                logger.error("the simulation thread did not stop within %.1f s", timeout)
            self._thread = None
        self._loader.wait_idle(timeout)
        self._session.teaching.close()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.tick()
                if not self._pacer.behind:  # up to date: sleep until the next batch (or a command)
                    # Nobody watching: wake up rarely (a command, e.g. a browser connecting, wakes it at once).
                    quiet = self._session.idle or self._session.resting
                    self._wake.wait(IDLE_PERIOD if quiet else self._batch_period)
                    self._wake.clear()
                else:  # behind: yield the GIL briefly (the render thread needs it too), then catch up
                    time.sleep(0)
            except Exception as exc:  # last resort: the thread must never die
                logger.exception("simulation thread: unexpected error")
                with self._lock:
                    self._session.pause_with_error(f"internal error: {type(exc).__name__}: {exc}")
                    try:
                        self._publish()
                    except Exception:  # the frame cannot be built: keep the previous one, stay alive
                        logger.exception("simulation thread: cannot publish a frame")
                self._wake.wait(self._batch_period)
                self._wake.clear()

    def _publish(self) -> None:
        s = self._session
        now = self._clock()
        self._rate.update(now, s.recorder.time(s.arms.main.t), s.steps, s.playing and not s.resting)
        s.teaching.update(s, now)
        self._seq += 1
        self.frame = self._builder.build(s, self._seq, self._applied, (self._rate.rtf, self._rate.step_rate))
        self.published.set()
