"""The simulation thread: the only writer of simulation state.

A :class:`Runner` owns one ``fi_core.Simulation`` per displayed arm: the main arm (the method chosen in the
GUI, FI by default) and optional "ghost" arms driven by DLS and by pinv from the same reference, with the
same gains, task, obstacle and joint locks. It

* steps every arm at a fixed dt (1 ms) paced to the wall clock, catching up after a late wake-up by running
  several steps; when the machine is too slow it drops the debt instead of spiralling, so the real-time
  factor (RTF) shown in the GUI falls below 1 and the demo stays responsive;
* applies queued :mod:`app.commands` between steps (a flood of gizmo drags is coalesced to the latest);
* records bounded :mod:`app.history` for the plots, the trails and the CSV export;
* publishes an immutable :class:`Frame` (a snapshot of everything the scene and the GUI show) after each
  batch of steps; readers take ``runner.frame`` without locking;
* never dies: a failing step (``fi_core.NumericalError`` or anything else) pauses the run and records the
  message for the status line; a rejected command (e.g. a typed gain out of range) only records a notice.
  :class:`app.commands.Reset` recovers.

Tests drive it synchronously with :meth:`Runner.process_pending` and :meth:`Runner.advance` (no thread, no
sleeping); :meth:`Runner.start` / :meth:`Runner.stop` run the real thread.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

import fi_core as fc
from app import commands as cmd
from app import diagnostics, targets
from app.diagnostics import Diagnostics
from app.history import History

logger = logging.getLogger(__name__)

GHOST_METHODS = ("dls", "pinv")
"""Methods that can drive a ghost arm."""
ARMS = ("main", *GHOST_METHODS)
DEFAULT_SPEED_LIMIT = 2 * math.pi
"""Default joint speed limit of every displayed arm, rad/s (one turn per second)."""
TIME_SCALE_RANGE = (0.05, 2.0)
SPEED_LIMIT_RANGE = (0.1, 100.0)


def load_cases() -> Any | None:
    """The paper's case studies module ``app.paper.cases`` if it is installed, else None.

    Contract: ``CASES`` (name -> case) and ``build(name, units="m")``
    returning an object with the robot name, ``q0``, ``joint_mask``, ``params`` (``SimulationParams``),
    ``reference``, ``duration`` and ``obstacle``.
    """
    try:
        from app.paper import cases
    except ImportError:
        return None
    return cases if hasattr(cases, "CASES") and hasattr(cases, "build") else None


def method_label(params: fc.SimulationParams) -> str:
    """Human-readable method, e.g. "FI composite (eq. 18)"."""
    if params.method == "fi":
        eq = {"composite": "18", "right": "14", "left": "16"}[params.law]
        return f"FI {params.law} (eq. {eq}){'' if params.modified else ', plain u = Theta v'}"
    return {"pinv": "pinv", "dls": "DLS", "transpose": "transpose"}[params.method]


@dataclass(frozen=True)
class ArmFrame:
    """One displayed arm in a :class:`Frame`."""

    q: np.ndarray
    """(n,) joint positions."""
    label: str
    """Method label."""
    diagnostics: Diagnostics | None
    """Latest recorded diagnostics (None before the first recorded step)."""


@dataclass(frozen=True)
class Frame:
    """Everything the scene and the GUI display, at one instant. Immutable; a new one per batch of steps."""

    seq: int
    """Increases with every published frame."""
    model_version: int
    """Increases when the robot changes (the scene rebuilds its meshes)."""
    robot: str
    n_dof: int
    t: float
    """Simulation time of the main arm, s."""
    arms: dict[str, ArmFrame]
    """The main arm and the enabled ghosts."""
    ee_position: np.ndarray
    """(3,) main end-effector position, m."""
    ee_wxyz: np.ndarray
    """(4,) main end-effector orientation."""
    target_position: np.ndarray
    """(3,) reference position at t, m."""
    target_wxyz: np.ndarray
    """(4,) reference orientation at t."""
    target_source: str
    target_version: int
    """Increases whenever the runner itself moves the dragged target (reset, preset, new robot)."""
    obstacle_enabled: bool
    obstacle_center: np.ndarray
    obstacle_wxyz: np.ndarray
    obstacle_radii: np.ndarray
    obstacle_alpha: float
    obstacle_version: int
    """Increases whenever the runner itself moves the obstacle (new robot, case)."""
    control_points: np.ndarray
    """(P, 3) world positions where f is evaluated (empty without obstacle)."""
    control_point_mode: str
    params: fc.SimulationParams
    """Parameters of the main arm."""
    params_version: int
    """Increases when the runner changed parameters by itself (case, robot): the GUI resynchronises."""
    ghosts: tuple[str, ...]
    playing: bool
    error: str | None
    """Why the run paused (a failed step), or None."""
    notice: str | None
    """Latest rejected command or other information, or None."""
    warning: str | None
    """Near-singular warning for the main arm, or None."""
    rtf: float
    """Real-time factor over the last second (simulated / wall time; 0 when paused)."""
    step_rate: float
    """Simulation steps per wall-clock second over the last second."""
    step_cost: float
    """Wall time of one step of all arms, s (moving average)."""
    time_scale: float
    trajectory_speed: float
    case: str | None
    """The paper's case study being played, or None."""


@dataclass
class _Arm:
    sim: fc.Simulation
    time_offset: float = 0.0
    """Main time minus this arm's time (a ghost enabled mid-run starts at t = 0 of its own)."""
    diagnostics: Diagnostics | None = None


@dataclass(frozen=True)
class _Shifted:
    """A reference seen ``offset`` seconds later: ``sample(t) = inner.sample(t + offset)``."""

    inner: fc.Reference
    offset: float

    def sample(self, t: float) -> fc.ReferenceSample:
        return self.inner.sample(t + self.offset)


@dataclass
class _Rate:
    """Real-time factor and step rate over a sliding window of about ``window`` seconds."""

    window: float = 1.0
    wall0: float = field(default_factory=time.perf_counter)
    sim0: float = 0.0
    steps0: int = 0
    rtf: float = 0.0
    step_rate: float = 0.0

    def update(self, wall: float, sim_time: float, steps: int, playing: bool) -> None:
        elapsed = wall - self.wall0
        if not playing:
            self.rtf, self.step_rate = 0.0, 0.0
            self.wall0, self.sim0, self.steps0 = wall, sim_time, steps
        elif elapsed >= self.window:
            self.rtf = max(sim_time - self.sim0, 0.0) / elapsed
            self.step_rate = (steps - self.steps0) / elapsed
            self.wall0, self.sim0, self.steps0 = wall, sim_time, steps


class Runner:
    """The simulation state machine, and the thread that runs it.

    Args:
        model: A ``robots.RobotModel`` (or anything with ``name``, ``chain``, ``ee_link``, ``q_default``,
            ``presets``, ``planar_axes``).
        dt: Simulation step, s.
        params: Initial parameters of the main arm (default: ``SimulationParams()`` with the speed limit).
        ghosts: Ghost methods enabled at start (subset of ``GHOST_METHODS``).
        load_model: ``(name_or_path, ee_link) -> model`` used by :class:`app.commands.SwitchRobot`
            (default ``robots.load``).
        history_seconds: Seconds of history kept for the CSV export.
        record_every: Record one history row every this many steps (10 -> 100 Hz at dt = 1 ms).
        batch_period: Wall-clock seconds between wake-ups of the thread (it runs the steps that are due).
        max_lag: Largest simulation debt kept, s; beyond it the run slows down instead of catching up.
        model_source: ``(name or URDF path, ee_link)`` the model was loaded from (default its name), so
            that a :class:`app.commands.SwitchRobot` to the same robot is recognised and ignored.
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
    ) -> None:
        self.dt = float(dt)
        if not (0.0 < self.dt <= 0.1):
            raise fc.InvalidParameterError("dt", dt, "a step in (0, 0.1] s")
        for g in ghosts:
            if g not in GHOST_METHODS:
                raise fc.InvalidParameterError("ghost", g, "one of " + ", ".join(GHOST_METHODS))
        self._load_model = load_model
        self._record_every = max(1, int(record_every))
        self._history_rows = max(1, int(history_seconds / (self.dt * self._record_every)))
        self._batch_period = float(batch_period)
        self._max_lag = float(max_lag)
        # Full pose by default: the wrist, elbow and shoulder singularities of a 6-DoF arm are singularities
        # of its 6 x 6 Jacobian; its 3 x 6 position Jacobian (redundant) is singular only at the boundary.
        base = params or fc.SimulationParams(task="pose", joint_speed_limit=DEFAULT_SPEED_LIMIT)
        if base.joint_speed_limit is None:
            base = base.replace(joint_speed_limit=DEFAULT_SPEED_LIMIT)
        self._base_params = base
        self._ghosts_enabled = {g: g in ghosts for g in GHOST_METHODS}

        self._lock = threading.RLock()  # held while the state changes (by the thread or a synchronous call)
        self._queue: list[Any] = []
        self._queue_lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

        self._playing = True
        self._error: str | None = None
        self._paused_by_error = False
        self._notice: str | None = None
        self._time_scale = 1.0
        self._trajectory_speed = 1.0
        self._steps = 0
        self._force_record = False
        self._rate = _Rate()
        self._step_cost = 0.0
        self._seq = 0
        self._model_version = 0
        self._params_version = 0
        self._target_version = 0
        self._obstacle_version = 0
        self._case: str | None = None
        self._case_duration: float | None = None
        self._case_start: tuple[np.ndarray, fc.Reference] | None = None
        self.frame: Frame
        self._model_source = model_source or (model.name, None)
        self._install(model)

    # ================================================================== public API
    @property
    def model(self) -> Any:
        return self._model

    @property
    def history(self) -> History:
        return self._history

    @property
    def geometry(self) -> targets.ArmGeometry:
        """Base axis, shoulder and reach of the current robot (for trajectories, camera and scene sizes)."""
        return self._geometry

    @property
    def model_source(self) -> tuple[str, str | None]:
        """``(name or URDF path, ee_link)`` the current robot was loaded from."""
        return self._model_source

    @property
    def controlled_point(self) -> tuple[int, np.ndarray]:
        """(link index, (3,) point in that link's frame, m) that the task controls."""
        return self._ee_index, self._ee_point.copy()

    @property
    def record_period(self) -> float:
        """Simulated seconds between two history rows."""
        return self.dt * self._record_every

    @property
    def params(self) -> fc.SimulationParams:
        """Parameters of the main arm."""
        return self._params

    @property
    def playing(self) -> bool:
        return self._playing

    @property
    def error(self) -> str | None:
        return self._error

    @property
    def notice(self) -> str | None:
        return self._notice

    @property
    def target_source(self) -> str:
        return self._target_source

    @property
    def target_sources(self) -> tuple[str, ...]:
        """Valid names for :class:`app.commands.SetTargetSource`: "drag", the trajectories, the cases."""
        cases = load_cases()
        return ("drag", *targets.TRAJECTORIES, *(tuple(cases.CASES) if cases else ()))

    @property
    def ghosts(self) -> tuple[str, ...]:
        """Enabled ghost methods."""
        return tuple(g for g in GHOST_METHODS if self._ghosts_enabled[g])

    @property
    def obstacle(self) -> fc.Obstacle | None:
        """The obstacle in effect (None when off)."""
        return self._params.obstacle

    def simulation(self, arm: str = "main") -> fc.Simulation:
        """The ``fi_core.Simulation`` of an arm ("main", "dls", "pinv"). Read it only while the thread is stopped."""
        return self._arms[arm].sim

    def method_labels(self) -> dict[str, str]:
        return {name: method_label(arm.sim.params) for name, arm in self._arms.items()}

    def submit(self, command: Any) -> None:
        """Queue a command (thread-safe; returns at once). A gizmo drag replaces the pending one of its kind."""
        with self._queue_lock:
            if isinstance(command, cmd.COALESCE):
                self._queue = [c for c in self._queue if type(c) is not type(command)]
            self._queue.append(command)
        self._wake.set()

    def process_pending(self) -> None:
        """Apply every queued command now, in the calling thread, and publish a frame (for tests)."""
        with self._lock:
            self._drain()
            self._publish()

    def advance(self, steps: int = 1) -> Frame:
        """Apply pending commands, then run ``steps`` steps now if playing (synchronous; for tests).

        Commands submitted meanwhile are applied between steps, as in the thread.
        """
        with self._lock:
            self._drain()
            for _ in range(int(steps)):
                if not self._playing:
                    break
                self._step_all()
                if self._queue:
                    self._drain()
            self._publish()
            return self.frame

    def start(self) -> None:
        """Start the simulation thread (idempotent)."""
        if self._thread is not None and self._thread.is_alive():
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="fi-demo-simulation", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the thread and wait for it (at most ``timeout`` s)."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout)
            if self._thread.is_alive():
                logger.error("the simulation thread did not stop within %.1f s", timeout)
            self._thread = None

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    # ================================================================== the thread
    def _run(self) -> None:
        last = time.perf_counter()
        owed = 0.0  # simulated seconds due but not yet run
        while not self._stop.is_set():
            try:
                with self._lock:
                    self._drain()
                now = time.perf_counter()
                if self._playing:
                    owed = min(owed + (now - last) * self._time_scale, self._max_lag)
                    while owed >= self.dt and self._playing and not self._stop.is_set():
                        with self._lock:
                            if self._queue:
                                self._drain()
                            if not self._playing:
                                break
                            self._step_all()
                        owed -= self.dt
                        if time.perf_counter() - now > 2 * self._batch_period:
                            break  # too slow to catch up: publish, and keep the (capped) debt
                else:
                    owed = 0.0
                last = now
                with self._lock:
                    self._publish()
                if owed < self.dt:  # up to date: sleep until the next batch is due (or a command arrives)
                    self._wake.wait(self._batch_period)
                    self._wake.clear()
                else:  # behind: yield the GIL briefly (the render thread needs it too), then catch up
                    time.sleep(0)
            except Exception as exc:  # last resort: the thread must never die
                logger.exception("simulation thread: unexpected error")
                with self._lock:
                    self._pause_with_error(f"internal error: {type(exc).__name__}: {exc}")
                    try:
                        self._publish()
                    except Exception:  # the frame cannot be built: keep the previous one, stay alive
                        logger.exception("simulation thread: cannot publish a frame")
                self._wake.wait(self._batch_period)
                self._wake.clear()

    # ================================================================== stepping
    def _step_all(self) -> None:
        """One step of every enabled arm; a failure pauses the run with the message."""
        t0 = time.perf_counter()
        record = self._force_record or self._steps % self._record_every == 0
        self._force_record = False
        for name in self._arm_order():
            arm = self._arms[name]
            try:
                snap = arm.sim.step(self.dt)
                if record:
                    self._record(name, arm, snap)
            except Exception as exc:
                label = method_label(arm.sim.params)
                where = "main arm" if name == "main" else f"{name} ghost"
                self._pause_with_error(f"{where} ({label}) failed at t = {arm.sim.t:.3f} s: {exc}")
                logger.error("step failed (%s): %s", where, exc, exc_info=not isinstance(exc, fc.FiError))
                return
        self._steps += 1
        cost = time.perf_counter() - t0
        self._step_cost = cost if self._step_cost == 0.0 else 0.99 * self._step_cost + 0.01 * cost
        if self._case_duration is not None and self._arms["main"].sim.t >= self._case_duration:
            self._restart_case()

    def _record(self, name: str, arm: _Arm, snap: fc.Snapshot) -> None:
        params = arm.sim.params
        ref = arm.sim.reference.sample(snap.t)
        diag = diagnostics.compute(snap, params, ref)
        arm.diagnostics = diag
        t_main = snap.t + arm.time_offset
        row = np.concatenate(
            (
                [t_main],
                snap.q,
                snap.q_dot,
                snap.position_ref,
                snap.quat_ref,
                snap.position,
                [
                    diag.error_position,
                    diag.error_orientation,
                    diag.manipulability,
                    diag.sigma_min,
                    diag.speed_commanded,
                    diag.speed_applied,
                    diag.residual,
                    diag.f,
                ],
            )
        )
        self._history.buffers[name].append(np.where(np.isfinite(row), row, np.finfo(float).max))

    def _arm_order(self) -> list[str]:
        return ["main", *(g for g in GHOST_METHODS if self._ghosts_enabled[g])]

    def _pause_with_error(self, message: str) -> None:
        self._playing = False
        self._paused_by_error = True
        self._error = message

    # ================================================================== commands
    def _drain(self) -> None:
        with self._queue_lock:
            pending, self._queue = self._queue, []
        for command in pending:
            self._apply(command)

    def _apply(self, command: Any) -> None:
        self._force_record = True  # the next step shows the effect at once (status line, plots)
        handler = self._HANDLERS.get(type(command))
        if handler is None:
            self._notice = f"unknown command {command!r}"
            logger.warning(self._notice)
            return
        try:
            handler(self, command)
        except fc.FiError as exc:  # a bad value from the GUI: say why, keep running
            self._notice = f"rejected: {exc}"
            logger.warning("command %r rejected: %s", command, exc)
        except Exception as exc:
            self._notice = f"command failed: {type(exc).__name__}: {exc}"
            logger.exception("command %r failed", command)

    def _on_set_target(self, c: cmd.SetTarget) -> None:
        pose = fc.StaticPose(np.asarray(c.position, dtype=float), np.asarray(c.wxyz, dtype=float))
        self._leave_case()
        self._drag_pose = pose
        self._target_source = "drag"
        self._set_reference(pose)

    def _on_reset_target(self, _: cmd.ResetTargetToEndEffector) -> None:
        self._leave_case()
        self._target_to_end_effector()

    def _on_set_target_source(self, c: cmd.SetTargetSource) -> None:
        if c.name == self._target_source:
            return
        cases = load_cases()
        if c.name == "drag":
            self._leave_case()
            self._target_source = "drag"
            self._drag_pose = self._current_target_pose()
            self._target_version += 1
            self._set_reference(self._drag_pose)
        elif c.name in targets.TRAJECTORIES:
            self._leave_case()
            t = self._arms["main"].sim.t
            inner = targets.build_trajectory(c.name, self._geometry, self._current_target_pose())
            self._target_source = c.name
            self._set_reference(targets.Retimed(inner, t, self._trajectory_speed))
        elif cases is not None and c.name in cases.CASES:
            self._load_case(c.name)
        else:
            raise fc.InvalidParameterError("target source", c.name, "one of " + ", ".join(self.target_sources))

    def _on_set_speed(self, c: cmd.SetTrajectorySpeed) -> None:
        speed = _check_range("trajectory speed", c.speed, 0.05, 10.0)
        self._trajectory_speed = speed
        ref = self._arms["main"].sim.reference
        if isinstance(ref, targets.Retimed):
            self._set_reference(ref.with_speed(self._arms["main"].sim.t, speed))

    def _on_set_obstacle_pose(self, c: cmd.SetObstaclePose) -> None:
        center = np.asarray(c.position, dtype=float)
        R = fc.quaternion.as_matrix(fc.quaternion.normalize(np.asarray(c.wxyz, dtype=float), "obstacle orientation"))
        fc.Obstacle(center, self._obstacle_radii, R, self._obstacle_alpha)  # validates before anything changes
        self._obstacle_center, self._obstacle_rotation = center, R
        self._push_params(self._params)

    def _on_update_obstacle(self, c: cmd.UpdateObstacle) -> None:
        radii = self._obstacle_radii if c.radii is None else np.asarray(c.radii, dtype=float)
        alpha = self._obstacle_alpha if c.alpha is None else c.alpha
        fc.Obstacle(self._obstacle_center, radii, self._obstacle_rotation, alpha)  # validates
        if c.control_points is not None:
            fc.make_control_points(self._model.chain, c.control_points, self._ee_index, self._ee_point)
            self._control_point_mode = c.control_points
        if c.enabled is not None:
            self._obstacle_enabled = bool(c.enabled)
        self._obstacle_radii, self._obstacle_alpha = radii, float(alpha)
        self._push_params(self._params)

    def _on_update_params(self, c: cmd.UpdateParams) -> None:
        changes = dict(c.changes)
        for forbidden in ("obstacle", "joint_mask", "joint_speed_limit"):
            if forbidden in changes:
                raise fc.InvalidParameterError(
                    "parameter", forbidden, "a field other than obstacle/joint_mask/joint_speed_limit (own commands)"
                )
        self._push_params(self._params.replace(**changes))

    def _on_set_joint_lock(self, c: cmd.SetJointLock) -> None:
        n = self._model.chain.n_dof
        if not (isinstance(c.index, (int, np.integer)) and 0 <= int(c.index) < n):
            raise fc.InvalidParameterError("joint index", c.index, f"an integer in [0, {n - 1}]")
        mask = list(self._params.joint_mask or (True,) * n)
        mask[int(c.index)] = not bool(c.locked)
        self._push_params(self._params.replace(joint_mask=tuple(mask)))

    def _on_reset_theta(self, _: cmd.ResetTheta) -> None:
        for arm in self._arms.values():
            arm.sim.reset_theta()

    def _on_set_ghost(self, c: cmd.SetGhost) -> None:
        if c.method not in GHOST_METHODS:
            raise fc.InvalidParameterError("ghost", c.method, "one of " + ", ".join(GHOST_METHODS))
        enabled = bool(c.enabled)
        if self._ghosts_enabled[c.method] == enabled:
            return
        self._ghosts_enabled[c.method] = enabled
        if enabled:  # start from where the main arm is now, on the same clock
            main, ghost = self._arms["main"], self._arms[c.method]
            ghost.sim.reset(main.sim.q)
            ghost.time_offset = main.sim.t - ghost.sim.t
            ghost.diagnostics = None
            self._set_reference(self._reference)
            self._history.buffers[c.method].clear()

    def _on_set_speed_limit(self, c: cmd.SetSpeedLimit) -> None:
        limit = _check_range("joint speed limit", c.limit, *SPEED_LIMIT_RANGE)
        self._push_params(self._params.replace(joint_speed_limit=limit))

    def _on_apply_preset(self, c: cmd.ApplyPreset) -> None:
        presets = self._presets()
        if c.name not in presets:
            raise fc.InvalidParameterError("preset", c.name, "one of " + ", ".join(repr(p) for p in presets))
        self._leave_case()
        q = presets[c.name]
        for arm in self._arms.values():
            arm.sim.set_q(q)
            arm.sim.reset_theta()
        self._target_to_end_effector()
        self._clear_trails()

    def _on_switch_robot(self, c: cmd.SwitchRobot) -> None:
        if (c.name, c.ee_link) in (self._model_source, (self._model.name, None)):
            return
        model = self._load(c.name, c.ee_link)
        self._model_source = (c.name, c.ee_link)
        self._case = None
        self._case_duration = None
        self._install(model)
        self._notice = f"loaded {model.name}"

    def _on_load_case(self, c: cmd.LoadCase) -> None:
        self._load_case(c.name)

    def _on_set_playing(self, c: cmd.SetPlaying) -> None:
        if c.playing and self._error is not None:
            self._notice = "press Reset to recover from the error first"
            return
        self._playing = bool(c.playing)

    def _on_step_once(self, c: cmd.StepOnce) -> None:
        count = int(_check_range("step count", c.count, 1, 10_000))
        if self._error is not None:
            self._notice = "press Reset to recover from the error first"
            return
        was_playing, self._playing = self._playing, True
        for _ in range(count):
            self._step_all()
            if not self._playing:  # a fault
                return
        self._playing = was_playing

    def _on_reset(self, _: cmd.Reset) -> None:
        self._error = None
        if self._paused_by_error:
            self._playing = True
            self._paused_by_error = False
        if self._case is not None:
            self._restart_case()
            return
        for arm in self._arms.values():
            arm.sim.reset(self._model.q_default)
            arm.time_offset = 0.0
            arm.diagnostics = None
        if self._target_source == "drag":
            self._target_to_end_effector()
        else:
            inner = targets.build_trajectory(self._target_source, self._geometry, self._home_pose())
            self._set_reference(targets.Retimed(inner, 0.0, self._trajectory_speed))
            self._target_version += 1
        self._history.clear()
        self._notice = None

    def _on_set_time_scale(self, c: cmd.SetTimeScale) -> None:
        self._time_scale = _check_range("time scale", c.scale, *TIME_SCALE_RANGE)

    _HANDLERS: ClassVar[dict[type, Callable[[Runner, Any], None]]] = {
        cmd.SetTarget: _on_set_target,
        cmd.ResetTargetToEndEffector: _on_reset_target,
        cmd.SetTargetSource: _on_set_target_source,
        cmd.SetTrajectorySpeed: _on_set_speed,
        cmd.SetObstaclePose: _on_set_obstacle_pose,
        cmd.UpdateObstacle: _on_update_obstacle,
        cmd.UpdateParams: _on_update_params,
        cmd.SetJointLock: _on_set_joint_lock,
        cmd.ResetTheta: _on_reset_theta,
        cmd.SetGhost: _on_set_ghost,
        cmd.SetSpeedLimit: _on_set_speed_limit,
        cmd.ApplyPreset: _on_apply_preset,
        cmd.SwitchRobot: _on_switch_robot,
        cmd.LoadCase: _on_load_case,
        cmd.SetPlaying: _on_set_playing,
        cmd.StepOnce: _on_step_once,
        cmd.Reset: _on_reset,
        cmd.SetTimeScale: _on_set_time_scale,
    }

    # ================================================================== state helpers
    def _install(self, model: Any) -> None:
        """(Re)build every arm on a robot, at its home pose, with the target on its end-effector."""
        chain = model.chain
        self._model = model
        self._ee_index = chain.link_index(model.ee_link)
        q0 = np.asarray(model.q_default, dtype=float)
        axes = tuple(model.planar_axes) if getattr(model, "planar_axes", None) else (0, 1, 2)
        # A planar arm tracks a position in its plane; a spatial arm keeps the task chosen so far.
        current = getattr(self, "_params", self._base_params)
        task = "position" if getattr(model, "planar_axes", None) else current.task
        self._params = current.replace(position_axes=axes, joint_mask=None, obstacle=None, task=task)
        self._geometry = targets.ArmGeometry.from_chain(chain, q0, self._ee_index, None, model.planar_axes)
        self._history = History(ARMS, chain.n_dof, self._history_rows)
        # Obstacle: off; a sphere of 0.15 x reach half way between the shoulder and the end-effector.
        p_ee = chain.link_transform(q0, self._ee_index)[:3, 3]
        self._obstacle_enabled = False
        self._obstacle_center = 0.5 * (p_ee + self._geometry.shoulder)
        self._obstacle_rotation = np.eye(3)
        self._obstacle_radii = np.full(3, 0.15 * self._geometry.reach)
        self._obstacle_alpha = 1.0
        self._control_point_mode = "ee"
        self._build_arms(q0, model.ee_link, np.zeros(3))
        self._target_to_end_effector()
        self._model_version += 1
        self._params_version += 1
        self._obstacle_version += 1
        self._publish()

    def _build_arms(self, q: np.ndarray, ee_link: str | int, ee_point: np.ndarray) -> None:
        """New simulations (t = 0, Theta = 0) of every arm at q, controlling the point ``ee_point`` (m) of
        link ``ee_link`` (the model's end-effector origin, except in some of the paper's cases)."""
        chain = self._model.chain
        self._ee_index = chain.link_index(ee_link)
        self._ee_point = np.asarray(ee_point, dtype=float).copy()
        self._arms = {}
        for name in ARMS:
            self._arms[name] = _Arm(fc.Simulation(chain, q0=q, ee_link=self._ee_index, ee_point=self._ee_point))
        self._push_params(self._params)

    def _load(self, name: str, ee_link: str | None) -> Any:
        if self._load_model is None:
            import robots

            return robots.load(name, ee_link=ee_link)
        return self._load_model(name, ee_link)

    def _presets(self) -> dict[str, np.ndarray]:
        return {"home": np.asarray(self._model.q_default, dtype=float), **dict(self._model.presets)}

    def _push_params(self, params: fc.SimulationParams) -> None:
        """Validate and install parameters (with the current obstacle) on every arm, atomically."""
        obstacle = None
        if self._obstacle_enabled:
            obstacle = fc.Obstacle(
                self._obstacle_center, self._obstacle_radii, self._obstacle_rotation, self._obstacle_alpha
            )
        params = params.replace(obstacle=obstacle)
        per_arm = {name: params if name == "main" else params.replace(method=name) for name in ARMS}
        points = fc.make_control_points(self._model.chain, self._control_point_mode, self._ee_index, self._ee_point)
        # The main arm first: if it rejects the parameters (e.g. a joint mask of the wrong length) nothing
        # has changed yet; the ghosts' parameters differ only by the method, so they accept them too.
        for name in ARMS:
            self._arms[name].sim.set_params(per_arm[name])
            self._arms[name].sim.set_control_points(points)
        self._params = params

    def _set_reference(self, reference: fc.Reference) -> None:
        self._reference = reference
        for arm in self._arms.values():
            arm.sim.set_reference(reference if arm.time_offset == 0.0 else _Shifted(reference, arm.time_offset))

    def _current_target_pose(self) -> fc.StaticPose:
        main = self._arms["main"].sim
        s = main.reference.sample(main.t)
        return fc.StaticPose(s.position, s.quat)

    def _home_pose(self) -> fc.StaticPose:
        chain = self._model.chain
        T = chain.link_transform(np.asarray(self._model.q_default, dtype=float), self._ee_index)
        return fc.StaticPose(T[:3, :3] @ self._ee_point + T[:3, 3], fc.quaternion.from_matrix(T[:3, :3]))

    def _target_to_end_effector(self) -> None:
        self._target_source = "drag"
        self._drag_pose = self._arms["main"].sim.current_pose()
        self._set_reference(self._drag_pose)
        self._target_version += 1

    def _clear_trails(self) -> None:
        self._history.clear()

    # ------------------------------------------------------------------ the paper's case studies
    def _load_case(self, name: str) -> None:
        cases = load_cases()
        if cases is None:
            raise fc.InvalidParameterError("case", name, "a case of app.paper.cases (not installed yet)")
        if name not in cases.CASES:
            raise fc.InvalidParameterError("case", name, "one of " + ", ".join(repr(c) for c in cases.CASES))
        case = cases.build(name, units="m")
        if case.robot != self._model.name:
            self._install(self._load(case.robot, None))
            self._model_source = (case.robot, None)
        params = case.params
        self._obstacle_enabled = case.obstacle is not None
        if case.obstacle is not None:
            self._obstacle_center = np.asarray(case.obstacle.center, dtype=float)
            self._obstacle_radii = np.asarray(case.obstacle.radii, dtype=float)
            self._obstacle_rotation = np.asarray(case.obstacle.rotation, dtype=float)
            self._obstacle_alpha = float(case.obstacle.alpha)
            self._obstacle_version += 1
        fc.make_control_points(
            self._model.chain, case.control_points, self._model.chain.link_index(case.ee_link), case.ee_point
        )
        self._control_point_mode = case.control_points
        # The case's gains, task and locks; the displayed arms keep the demo's joint speed limit.
        self._params = params.replace(
            joint_mask=None if case.joint_mask is None else tuple(case.joint_mask),
            joint_speed_limit=self._params.joint_speed_limit,
        )
        self._case = name
        self._case_duration = float(case.duration)
        self._case_start = (np.asarray(case.q0, dtype=float), case.reference)
        self._build_arms(np.asarray(case.q0, dtype=float), case.ee_link, case.ee_point)
        self._target_source = name
        self._params_version += 1
        self._restart_case()

    def _restart_case(self) -> None:
        """Back to t = 0 of the loaded case (it loops: called again when its duration has elapsed)."""
        if self._case_start is None:
            return
        q0, reference = self._case_start
        for arm in self._arms.values():
            arm.sim.reset(q0)
            arm.time_offset = 0.0
            arm.diagnostics = None
        self._set_reference(targets.Retimed(reference, 0.0, self._trajectory_speed))
        self._target_version += 1
        self._history.clear()

    def _leave_case(self) -> None:
        """Stop playing a case; the controlled point goes back to the model's end-effector (locks, gains stay).

        The target stays where the case's reference was, so nothing jumps but the controlled point."""
        if self._case is None:
            return
        self._case = None
        self._case_duration = None
        self._case_start = None
        model_ee = self._model.chain.link_index(self._model.ee_link)
        if self._ee_index != model_ee or np.any(self._ee_point != 0.0):
            main = self._arms["main"].sim
            ref = main.reference.sample(main.t)
            self._build_arms(main.q, model_ee, np.zeros(3))
            self._set_reference(fc.StaticPose(ref.position, ref.quat))

    # ================================================================== publication
    def _publish(self) -> None:
        main = self._arms["main"].sim
        chain = self._model.chain
        q = main.q
        state = chain.forward(q)
        T_ee = state.T_world_link[self._ee_index]
        ref = main.reference.sample(main.t)
        if self._params.obstacle is not None:
            cp = main.control_points
            T = state.T_world_link[list(cp.links)]
            points = (T[:, :3, :3] @ cp.points[..., None])[..., 0] + T[:, :3, 3]
        else:
            points = np.zeros((0, 3))
        arms = {}
        for name in self._arm_order():
            arm = self._arms[name]
            arms[name] = ArmFrame(arm.sim.q, method_label(arm.sim.params), arm.diagnostics)
        warning = None
        if arms["main"].diagnostics is not None:
            warning = diagnostics.near_singular_message(arms["main"].diagnostics, self._params)
        wall = time.perf_counter()
        self._rate.update(wall, main.t, self._steps, self._playing)
        self._seq += 1
        self.frame = Frame(
            seq=self._seq,
            model_version=self._model_version,
            robot=self._model.name,
            n_dof=chain.n_dof,
            t=main.t,
            arms=arms,
            ee_position=T_ee[:3, :3] @ self._ee_point + T_ee[:3, 3],
            ee_wxyz=fc.quaternion.from_matrix(T_ee[:3, :3]),
            target_position=np.array(ref.position, dtype=float),
            target_wxyz=np.array(ref.quat, dtype=float),
            target_source=self._target_source,
            target_version=self._target_version,
            obstacle_enabled=self._obstacle_enabled,
            obstacle_center=self._obstacle_center.copy(),
            obstacle_wxyz=fc.quaternion.from_matrix(self._obstacle_rotation),
            obstacle_radii=self._obstacle_radii.copy(),
            obstacle_alpha=self._obstacle_alpha,
            obstacle_version=self._obstacle_version,
            control_points=points,
            control_point_mode=self._control_point_mode,
            params=self._params,
            params_version=self._params_version,
            ghosts=self.ghosts,
            playing=self._playing,
            error=self._error,
            notice=self._notice,
            warning=warning,
            rtf=self._rate.rtf,
            step_rate=self._rate.step_rate,
            step_cost=self._step_cost,
            time_scale=self._time_scale,
            trajectory_speed=self._trajectory_speed,
            case=self._case,
        )


def _check_range(name: str, value: Any, low: float, high: float) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise fc.InvalidParameterError(name, value, f"a finite number in [{low:g}, {high:g}]") from None
    if isinstance(value, bool) or not math.isfinite(x) or not (low <= x <= high):
        raise fc.InvalidParameterError(name, value, f"a finite number in [{low:g}, {high:g}]")
    return x
