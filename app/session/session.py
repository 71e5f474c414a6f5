"""The demo's state machine: one robot, its arms, the target, the obstacle, the case, the recorder.

A :class:`Session` knows nothing of threads, clocks or browsers. :mod:`app.session.dispatch` turns each
command into calls of the operations below; :meth:`Session.step` advances every arm by dt; the runner
(:mod:`app.session.runner`) does both on its one thread and publishes :class:`app.session.frame.Frame`.

Invariants kept by every operation:

* the arms, the parameters, the obstacle and the reference always belong to the same robot and the same
  length unit (``units``: metres, or centimetres while Case III plays);
* parameters and obstacle are validated before anything changes (a rejected change changes nothing);
* the session clock (``recorder``) never runs backwards; it restarts at 0 only with a cleared history.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

import fi_core as fc
from app import trajectories
from app.defaults import DEFAULT_SPEED_LIMIT
from app.session import case_player
from app.session.arms import ARMS, GHOST_METHODS, ArmSet, ArmStepError
from app.session.case_player import CasePlayer
from app.session.joint_limits import JointLimitSettings
from app.session.loader import load_robot
from app.session.obstacle import ObstacleSettings
from app.session.recorder import Recorder
from app.session.target_source import TargetSource
from app.session.teaching import Teaching
from app.session.units import METRES, Units

KEPT_ON_SWITCH = ("method", "law", "joint_speed_limit")
"""Parameters a robot switch keeps (what is compared, and how fast the displayed arms may move); every other
one starts from the session's defaults."""

RobotChoices = Mapping[str, tuple[str, "str | None"]]
"""Robot dropdown label -> (bundled name or URDF path given at start-up, ee_link or None)."""


class Session:
    """The state of the demo and the operations that change it.

    Args:
        model: The robot at start (a ``robots.RobotModel``).
        dt: Simulation step, s.
        params: Parameters of the main arm (default: full pose, the joint speed limit on).
        ghosts: Ghost methods enabled at start.
        robot_choices: The robots the Robot dropdown may switch to (label -> source); the first whose source
            is ``model_source`` is the current one.
        model_source: ``(name or path, ee_link)`` the model was loaded from.
        load_model: ``(source, ee_link) -> model`` (default ``robots.shared`` for a bundled robot, else
            ``robots.load``), run by ``request_load``.
        request_load: ``(what, job) -> request number``: runs ``job`` off the simulation thread and
            delivers its result as an ``app.session.loader.Loaded`` (the runner wires its loader here).
        history_seconds: Seconds of history kept.
        record_period: Simulated seconds between two history rows.
        sweep_cluster: Where the gain map runs its tiles (``app.sweep.cluster.ClusterSpec``, or None).
    """

    def __init__(
        self,
        model: Any,
        *,
        dt: float,
        params: fc.SimulationParams | None,
        ghosts: tuple[str, ...],
        robot_choices: RobotChoices,
        model_source: tuple[str, str | None],
        load_model: Callable[[str, str | None], Any] | None,
        request_load: Callable[[str, Callable[[], Any]], int],
        history_seconds: float,
        record_period: float,
        sweep_cluster: Any = None,
    ) -> None:
        self.dt = float(dt)
        if not (0.0 < self.dt <= 0.1):
            raise fc.InvalidParameterError("dt", dt, "a step in (0, 0.1] s")
        for g in ghosts:
            if g not in GHOST_METHODS:
                raise fc.InvalidParameterError("ghost", g, "one of " + ", ".join(GHOST_METHODS))
        # Full pose by default: the wrist, elbow and shoulder singularities of a 6-DoF arm are singularities
        # of its 6 x 6 Jacobian; its 3 x 6 position Jacobian (redundant) is singular only at the boundary.
        base = params or fc.SimulationParams(task="pose", joint_speed_limit=DEFAULT_SPEED_LIMIT)
        if base.joint_speed_limit is None:
            base = base.replace(joint_speed_limit=DEFAULT_SPEED_LIMIT)
        self.params = base
        self.defaults = base
        """The parameters a robot starts from (``install``) and "Restore defaults" goes back to, SI."""
        self.robot_choices = dict(robot_choices)
        self.request_load = request_load
        self._load_model = load_model
        self._ghosts = tuple(ghosts)
        self._record_period = float(record_period)
        self._capacity = max(1, int(history_seconds / self._record_period))
        self.pending: dict[int, Callable[[Any], None]] = {}
        """Background loads in flight: request number -> what to do with the result."""
        self.loading: tuple[str, str] | None = None
        """("robot", label) or ("case", name) being loaded, or None."""
        self.playing = True
        self.idle = False
        """True while nobody watches (no browser connected): the runner steps nothing, and owes nothing."""
        self.resting = False
        """True while nothing moves (``app.session.rest.at_rest``): the runner steps nothing until a command."""
        self.error: str | None = None
        self.paused_by_error = False
        self.notice: str | None = None
        self.time_scale = 1.0
        self.step_cost = 0.0
        self.steps = 0
        self.model_version = 0
        self.view_version = 0
        """Increases when the view should frame the scene again (:meth:`reframe`, a new robot, a case)."""
        self.obstacle_version = 0
        self.joint_limits = JointLimitSettings()
        """The joint-limit mode (off by default), applied to every arm by ``push_params``."""
        self.case = CasePlayer()
        self._case_titles: dict[str, str] | None = None
        self.last_main_snapshot: fc.Snapshot | None = None
        """The main arm's latest step (the filter view analyses it)."""
        self.last_snapshots: dict[str, fc.Snapshot] = {}
        """Every running arm's latest step (the per-method ellipsoids read them)."""
        self.teaching = Teaching(sweep_cluster)
        label = next((k for k, v in self.robot_choices.items() if tuple(v) == tuple(model_source)), None)
        if label is None:
            label = model.name
            self.robot_choices = {label: model_source, **self.robot_choices}
        self.robot_label = label
        self.install(model, label)

    # ------------------------------------------------------------------ robot
    def install(self, model: Any, label: str, units: Units = METRES) -> None:
        """Every arm on a robot at its default pose, target on its end-effector, obstacle off, history cleared."""
        self.model, self.robot_label, self.units = model, label, units
        self.chain = model.chain if units.s == 1.0 else model.chain.scaled(1.0 / units.s)
        planar = getattr(model, "planar_axes", None)
        axes = tuple(planar) if planar else (0, 1, 2)
        # A new robot starts from the defaults (a case's gains, w0 and task, or the user's, do not carry over to
        # a robot they were not chosen for); the method compared and the joint speed limit are kept. A planar
        # arm tracks a position in its plane.
        kept = {name: getattr(self.params, name) for name in KEPT_ON_SWITCH}
        task = "position" if planar else self.defaults.task
        self.params = self.defaults.replace(**kept, position_axes=axes, joint_mask=None, obstacle=None, task=task)
        q0 = np.asarray(model.q_default, dtype=float)
        ee = self.chain.link_index(model.ee_link)
        self.geometry = trajectories.ArmGeometry.from_chain(self.chain, q0, ee, None, planar)
        p_ee = self.chain.link_transform(q0, ee)[:3, 3]
        self.obstacle = ObstacleSettings.around(self.geometry.shoulder, p_ee, self.geometry.reach)
        self.recorder = Recorder(ARMS, self.chain.n_dof, self._capacity, self._record_period)
        self.case.stop()
        self.teaching.choose_plots(())  # a lesson step's chart choice ends with its scene
        self.build_arms(q0, ee, np.zeros(3))
        self.target = TargetSource(self.arms.main.current_pose())
        self.arms.set_reference(self.target.reference)
        self.model_version += 1
        self.view_version += 1
        self.obstacle_version += 1

    def build_arms(self, q: np.ndarray, ee_link: str | int, ee_point: np.ndarray) -> None:
        """New simulations (t = 0, Θ = 0) of every arm at q, controlling ``ee_point`` (session unit) of ``ee_link``."""
        ghosts = self.arms.enabled_ghosts if hasattr(self, "arms") else self._ghosts
        self.arms = ArmSet(self.chain, q, self.chain.link_index(ee_link), ee_point, ghosts)
        self.last_main_snapshot = None
        self.last_snapshots = {}
        self.push_params(self.params, self.obstacle)

    def load_model(self, source: str, ee_link: str | None) -> Any:
        """Load a robot (called on the loader's thread)."""
        return (self._load_model or load_robot)(source, ee_link)

    def presets(self) -> dict[str, np.ndarray]:
        return {"home": np.asarray(self.model.q_default, dtype=float), **dict(self.model.presets)}

    # ------------------------------------------------------------------ parameters and reference
    def push_params(self, params: fc.SimulationParams, obstacle: ObstacleSettings) -> None:
        """Validate and install parameters and obstacle on every arm, atomically (session unit)."""
        params = params.replace(obstacle=obstacle.in_force(), **self.joint_limits.fields(self.chain))
        points = fc.make_control_points(self.chain, obstacle.control_points, self.arms.ee_index, self.arms.ee_point)
        for ghost in self.arms.set_params(params, points):  # shown since the main arm changed method
            self.recorder.forget(ghost)
        self.params, self.obstacle = params, obstacle

    def set_joint_limits(self, settings: JointLimitSettings) -> None:
        """Install a joint-limit mode on every arm (nothing changes if the parameters are rejected)."""
        old, self.joint_limits = self.joint_limits, settings
        try:
            self.push_params(self.params, self.obstacle)
        except Exception:
            self.joint_limits = old
            raise

    def set_reference(self) -> None:
        """The arms follow the target source's reference."""
        self.arms.set_reference(self.target.reference)

    def target_to_end_effector(self) -> None:
        self.target.place(self.arms.main.current_pose())
        self.set_reference()

    # ------------------------------------------------------------------ the paper's cases
    def start_case(self, setup: Any, model: Any) -> None:
        """Play a case (its robot already loaded): its units, robot, q0, gains, locks, obstacle, reference."""
        units = Units(setup.units)
        if model.name != self.model.name or units != self.units:
            label = next((k for k, v in self.robot_choices.items() if v == (model.name, None)), model.name)
            self.install(model, label, units)
        self.obstacle = ObstacleSettings.from_obstacle(setup.obstacle, setup.control_points, self.obstacle)
        self.obstacle_version += 1
        # The case's gains, task and locks; the displayed arms keep the demo's joint speed limit. The paper's
        # cases have no joint limits: the mode goes off (the user may turn it on again during the case).
        self.joint_limits = self.joint_limits.replace(enabled=False)
        self.params = setup.params.replace(
            joint_mask=None if setup.joint_mask is None else tuple(setup.joint_mask),
            joint_speed_limit=self.params.joint_speed_limit,
        )
        self.build_arms(np.asarray(setup.q0, dtype=float), setup.ee_link, setup.ee_point)
        self.teaching.choose_plots(())
        self.case.start(setup)
        self.recorder.restart()
        self.target.play(setup.name, setup.reference)
        self.set_reference()
        self.view_version += 1

    def restart_case(self) -> None:
        """Back to the case's start (it loops); the session clock goes on."""
        self.recorder.rebase(self.arms.main.t)
        self.arms.reset(np.asarray(self.case.setup.q0, dtype=float))
        self.target.play(self.case.name, self.case.setup.reference)
        self.set_reference()

    def leave_case(self) -> str | None:
        """Stop playing a case: metres again, the robot's own end-effector, the case's joint locks released.

        The arms stay where they are and the target where the case's reference was; the clock goes on.
        Returns the notice saying what changed (None if no case was playing).
        """
        if self.case.setup is None:
            return None
        name, setup = self.case.name, self.case.setup
        self.teaching.choose_plots(())
        t, old = self.arms.main.t, self.units
        pose = self.target.pose_at(t)
        locked = self.params.joint_mask is not None and not all(self.params.joint_mask)
        params = old.params_to_si(self.params).replace(joint_mask=None)
        obstacle = self.obstacle.converted(old, METRES)
        self.case.stop()
        model_ee = self.model.chain.link_index(self.model.ee_link)
        if old != METRES or self.arms.ee_index != model_ee or np.any(setup.ee_point != 0.0):
            q = self.arms.main.q
            self.units, self.chain = METRES, self.model.chain
            q_home = np.asarray(self.model.q_default, dtype=float)
            planar = self.model.planar_axes
            self.geometry = trajectories.ArmGeometry.from_chain(self.chain, q_home, model_ee, None, planar)
            self.params, self.obstacle = params, obstacle
            self.build_arms(q, model_ee, np.zeros(3))
            self.recorder.rebase(t)
        else:
            self.push_params(params, obstacle)
        self.target.place(fc.StaticPose(old.to_si(pose.position), pose.quat))
        self.set_reference()
        return f"left {name}" + (": its joint locks are released" if locked else "")

    def reframe(self) -> None:
        """The view frames robot, target, path and gizmo again (a preset, a trajectory, a lesson step)."""
        self.view_version += 1

    # ------------------------------------------------------------------ running
    def rest(self, resting: bool) -> None:
        """Stop stepping while nothing moves (the runner, after ``rest.at_rest``), or wake up (any command)."""
        self.resting = bool(resting)

    def pause_with_error(self, message: str) -> None:
        self.playing = False
        self.paused_by_error = True
        self.error = message

    def step(self) -> None:
        """One step of every running arm (recording when due); a failure pauses the run with the message."""
        t0 = time.perf_counter()
        try:
            snaps = self.arms.step(self.dt)
        except ArmStepError as exc:
            self.pause_with_error(str(exc))
            return
        self.last_main_snapshot = snaps["main"]
        self.last_snapshots = snaps
        if self.recorder.due(snaps["main"].t):
            for name, snap in snaps.items():
                self.recorder.record(name, snap, self.arms.sims[name].params, self.units, self.arms.offsets[name])
        self.steps += 1
        cost = time.perf_counter() - t0
        self.step_cost = cost if self.step_cost == 0.0 else 0.99 * self.step_cost + 0.01 * cost
        if self.case.finished(self.arms.main.t):
            self.restart_case()

    def reset(self) -> None:
        """t = 0 at the default pose (the start of the case being played), Theta = 0, history and error cleared."""
        self.error = None
        if self.paused_by_error:
            self.playing, self.paused_by_error = True, False
        self.recorder.restart()
        self.notice = None
        if self.case.setup is not None:
            self.arms.reset(np.asarray(self.case.setup.q0, dtype=float))
            self.target.play(self.case.name, self.case.setup.reference)
            self.set_reference()
            return
        self.arms.reset(np.asarray(self.model.q_default, dtype=float))
        if self.target.name == "drag":
            self.target_to_end_effector()
        else:
            home = self.arms.main.current_pose()
            self.target.follow(self.target.name, self.geometry, home, 0.0)
            self.target.version += 1
            self.set_reference()

    def restore_defaults(self) -> None:
        """Every setting back to the robot's defaults (the case's own while one plays), then a Reset.

        Robot's defaults: the parameters the session started with (``defaults``: gains, task, method, speed
        limit), the obstacle off, the ghosts enabled at start, time scale and trajectory speed 1; the target
        back on the end-effector (drag). The session clock restarts at 0 with a cleared history.
        """
        self.time_scale = 1.0
        if self.paused_by_error:
            self.playing = True
        self.error, self.paused_by_error = None, False
        if self.case.setup is not None:
            self.start_case(self.case.setup, self.model)
            return
        self.params = self.defaults
        self.install(self.model, self.robot_label)
        for ghost in GHOST_METHODS:
            self.arms.enable(ghost, ghost in self._ghosts)

    def case_titles(self) -> dict[str, str]:
        """Case name -> title of the paper's case studies."""
        if self._case_titles is None:
            self._case_titles = case_player.titles()
        return self._case_titles
