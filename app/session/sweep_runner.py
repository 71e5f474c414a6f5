"""The gain map of the live session: its scenario, one sweep at a time in a worker process, and the result.

:func:`scenario_from_session` turns what the session runs now (robot, controlled point, task, gains, joint
locks, obstacle and its control points, the main arm's configuration and the reference from this instant
on) into an :class:`app.sweep.scenario.Scenario` in metres. :class:`SweepRunner` starts an
:class:`app.sweep.job.SweepJob` on it (a spawned process: the simulation thread keeps real time), polls it
at most ``POLL_PERIOD`` of the runner's clock, and publishes a :class:`SweepFrame` the view draws: the
progress, then the heat maps (drawn by matplotlib in the worker), the best cell and the grid.

No viser and no matplotlib here: the view shows the worker's image.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

import fi_core as fc
from app.session.units import METRES
from app.sweep import grid as grid_mod
from app.sweep.engine import SweepResult
from app.sweep.job import SweepJob
from app.sweep.scenario import MAX_DURATION, Scenario, default_duration
from app.trajectories import TimeShifted

POLL_PERIOD = 0.1
"""Seconds of the runner's clock between two polls of the worker."""
STATES = ("idle", "running", "done", "cancelled", "failed")


class SweepBusyError(fc.FiError, RuntimeError):
    """A sweep was asked for while one is running (one at a time)."""


@dataclass(frozen=True)
class ScaledReference:
    """A reference in a unit of ``s`` metres, seen in metres (Case III runs in centimetres)."""

    inner: fc.Reference
    s: float

    def sample(self, t: float) -> fc.ReferenceSample:
        r = self.inner.sample(t)
        return fc.ReferenceSample(np.asarray(r.position) * self.s, np.asarray(r.velocity) * self.s, r.quat, r.omega)


def scenario_from_session(session, duration: float | None = None) -> Scenario:
    """What the session's main arm runs from now on, as a sweep scenario in metres (Θ = 0 at its start).

    Args:
        session: The :class:`app.session.session.Session` (read on the runner's thread).
        duration: Simulated seconds (default: one period of the trajectory at its speed, 5 s towards a static
            target, at most 20 s).

    Raises:
        fi_core.InvalidParameterError: a duration outside (0, 20] s.
    """
    s, u = session, session.units
    main = s.arms.main
    reference = s.target.reference
    if duration is None:
        duration = default_duration(reference)
    elif isinstance(duration, bool) or not isinstance(duration, (int, float)) or not 0 < duration <= MAX_DURATION:
        raise fc.InvalidParameterError("sweep duration", duration, f"a number of seconds in (0, {MAX_DURATION:g}]")
    shifted: fc.Reference = TimeShifted(reference, float(main.t))
    params = u.params_to_si(main.params)
    chain, ee_point = s.model.chain if u.s != 1.0 else s.chain, u.to_si(s.arms.ee_point)
    if u.s != 1.0:
        shifted = ScaledReference(shifted, u.s)
        obstacle = s.obstacle.converted(u, METRES)
        params = params.replace(obstacle=obstacle.in_force())
    points = fc.make_control_points(chain, s.obstacle.control_points, s.arms.ee_index, ee_point)
    label = f"{s.model.name}, {s.target.name}, {params.task}"
    return Scenario(
        chain, s.arms.ee_index, ee_point, main.q.copy(), params, shifted, float(duration), s.dt, points, label
    )


@dataclass(frozen=True, eq=False)
class SweepFrame:
    """The gain map as the view shows it."""

    state: str
    """One of :data:`STATES`."""
    fraction: float
    """Progress in [0, 1]."""
    message: str
    """Progress or outcome, one line."""
    version: int
    """Increases with every finished sweep (the view swaps its image)."""
    result: SweepResult | None
    """The last finished sweep (plain arrays), or None."""
    image: np.ndarray | None
    """Its heat maps, (H, W, 3) uint8, or None."""
    robot_version: int
    """``Session.model_version`` the result was made on (apply refuses another robot's map)."""


class SweepRunner:
    """One sweep at a time, polled from the runner's thread.

    Args:
        context: The worker's start method (``app.sweep.job.CONTEXTS``).
        cluster: Where the worker runs the tiles: an ``app.sweep.cluster.ClusterSpec`` (``fi-demo --workers N``
            or ``--scheduler ADDRESS``), or None: in the worker process itself.
    """

    def __init__(self, context: str = "spawn", cluster=None) -> None:
        self.context = context
        self.cluster = cluster
        self.job: SweepJob | None = None
        self._last_poll = -math.inf
        self._robot_version = -1
        self._running_robot = -1
        self.frame = SweepFrame("idle", 0.0, "", 0, None, None, -1)

    @property
    def running(self) -> bool:
        return self.job is not None and self.frame.state == "running"

    def start(self, scenario: Scenario, grid: grid_mod.Grid, robot_version: int) -> None:
        """Start a sweep in a worker process.

        Raises:
            SweepBusyError: one is running (its progress is in the message).
        """
        if self.running:
            raise SweepBusyError(f"a sweep is already running ({self.frame.message}); cancel it first")
        self.job = SweepJob(scenario, grid, self.context, figure=True, cluster=self.cluster)
        self._running_robot = robot_version
        self._last_poll = -math.inf
        size = f"{grid.shape[1]} x {grid.shape[0]}"
        message = f"running {size} cells of {scenario.duration:g} s: starting the worker"
        self.frame = dataclasses.replace(self.frame, state="running", fraction=0.0, message=message)

    def cancel(self) -> None:
        """Ask the running sweep to stop (its worker reports "cancelled" at the next poll)."""
        if self.running:
            self.job.cancel()

    def poll(self, now: float) -> bool:
        """Read the worker's messages (at most every ``POLL_PERIOD`` s of ``now``); True if the frame changed."""
        if not self.running or now - self._last_poll < POLL_PERIOD:
            return False
        self._last_poll = now
        job = self.job
        progress = job.poll()
        f = self.frame
        if job.state == "running":
            self.frame = dataclasses.replace(f, fraction=progress.fraction, message=progress.message)
            return True
        if job.state == "done":
            result = job.result(timeout=1.0)
            self.frame = SweepFrame(
                "done", 1.0, _summary(result), f.version + 1, result, job.image, self._running_robot
            )
        elif job.state == "cancelled":
            self.frame = dataclasses.replace(f, state="cancelled", message="sweep cancelled")
        else:
            try:
                job.result(timeout=0.0)
            except fc.FiError as exc:
                self.frame = dataclasses.replace(f, state="failed", message=str(exc))
        job.close()
        self.job = None
        return True

    def wait(self, timeout: float) -> bool:
        """Block until the running sweep has finished (tests, shutdown); True if none runs any more."""
        if self.job is not None and not self.job.wait(timeout):
            return False
        self._last_poll = -math.inf
        self.poll(math.inf)
        return not self.running

    def close(self) -> None:
        """Stop the worker, if any (the app is shutting down)."""
        if self.job is not None:
            self.job.close()
            self.job = None
            self.frame = dataclasses.replace(self.frame, state="cancelled", message="sweep stopped")


def _summary(result: SweepResult) -> str:
    g = result.grid
    head = f"{g.size} cells in {result.elapsed:.1f} s"
    if result.best is None:
        return head + ": every cell diverged"
    gains = result.gains_at(result.best)
    best = ", ".join(f"{grid_mod.GAINS[k].label} = {v:.3g}" for k, v in gains.items())
    iy, ix = result.best
    error = result.metrics["max_position_error"][iy, ix]
    score = result.score[iy, ix]
    return f"{head}; best cell (ix {ix}, iy {iy}): {best}, max position error {error:.3g} m (score {score:.3g} m)"
