"""What each command does to the session: one named function per command type, looked up in ``HANDLERS``.

Commands carry SI values (metres, 1/(s m^2), ...); the functions convert them to the session's unit. A
value out of range raises ``fi_core.InvalidParameterError`` before anything changes;
:func:`app.session.command_table.apply` turns that into the notice on the status line and the run goes on.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

import fi_core as fc
from app import trajectories
from app.session import case_player
from app.session import commands as cmd
from app.session.loader import Loaded
from app.session.session import Session
from app.session.target_source import DRAG

TIME_SCALE_RANGE = (0.05, 2.0)
SPEED_LIMIT_RANGE = (0.1, 100.0)
TRAJECTORY_SPEED_RANGE = (0.05, 10.0)
STEP_COUNT_RANGE = (1, 10_000)
MAX_OBSTACLE_RADIUS = 10.0
"""Largest obstacle semi-axis, m (every arm here reaches about 1 m; 1e300 was applied)."""
OWN_COMMANDS = ("obstacle", "joint_mask", "joint_speed_limit", "position_axes", "joint_limits", "joint_limit_clamp")
"""SimulationParams fields that UpdateParams may not change (they have their own commands, or none)."""


def check_range(name: str, value: Any, low: float, high: float) -> float:
    """``value`` as a float in [low, high].

    Raises:
        InvalidParameterError: not a finite number in range (names the value and the range).
    """
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise fc.InvalidParameterError(name, value, f"a finite number in [{low:g}, {high:g}]") from None
    if isinstance(value, bool) or not math.isfinite(x) or not (low <= x <= high):
        raise fc.InvalidParameterError(name, value, f"a finite number in [{low:g}, {high:g}]")
    return x


def _pose(position: Any, wxyz: Any, what: str) -> tuple[np.ndarray, np.ndarray]:
    """A validated (3,) position, m, and unit quaternion (normalised) from a command."""
    try:
        p = np.asarray(position, dtype=float)
        quat = np.asarray(wxyz, dtype=float)
    except (TypeError, ValueError):
        raise fc.InvalidParameterError(f"{what} pose", (position, wxyz), "3 numbers and a quaternion") from None
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise fc.InvalidParameterError(f"{what} position", position, "3 finite numbers (m)")
    if quat.shape != (4,):
        raise fc.InvalidParameterError(f"{what} orientation", wxyz, "a quaternion of 4 numbers (wxyz)")
    return p, fc.quaternion.normalize(quat, f"{what} orientation")


# ---------------------------------------------------------------------------------------------- target
def set_target(s: Session, c: cmd.SetTarget) -> None:
    p, quat = _pose(c.position, c.wxyz, "target")
    notice = s.leave_case()
    s.target.drag(fc.StaticPose(s.units.from_si(p), quat))
    s.set_reference()
    if notice:
        s.notice = notice


def reset_target(s: Session, _: cmd.ResetTargetToEndEffector) -> None:
    s.notice = s.leave_case() or s.notice
    s.target_to_end_effector()


def set_target_source(s: Session, c: cmd.SetTargetSource) -> None:
    if c.name == s.target.name:
        return
    if c.name in s.case_titles():
        load_case(s, cmd.LoadCase(c.name))
        return
    if c.name != DRAG and c.name not in trajectories.TRAJECTORIES:
        valid = (DRAG, *trajectories.TRAJECTORIES, *s.case_titles())
        raise fc.InvalidParameterError("target source", c.name, "one of " + ", ".join(valid))
    s.notice = s.leave_case() or s.notice
    t = s.arms.main.t
    pose = s.target.pose_at(t)
    if c.name == DRAG:
        s.target.place(pose)
    else:
        s.target.follow(c.name, s.geometry, pose, t)
        s.reframe()  # the whole path in view
    s.set_reference()


def set_trajectory_speed(s: Session, c: cmd.SetTrajectorySpeed) -> None:
    s.target.set_speed(s.arms.main.t, check_range("trajectory speed", c.speed, *TRAJECTORY_SPEED_RANGE))
    s.set_reference()


# ---------------------------------------------------------------------------------------------- obstacle
def set_obstacle_pose(s: Session, c: cmd.SetObstaclePose) -> None:
    p, quat = _pose(c.position, c.wxyz, "obstacle")
    obstacle = s.obstacle.replace(center=s.units.from_si(p), rotation=fc.quaternion.as_matrix(quat))
    s.push_params(s.params, obstacle)


def update_obstacle(s: Session, c: cmd.UpdateObstacle) -> None:
    changes: dict[str, Any] = {}
    if c.enabled is not None:
        if not isinstance(c.enabled, (bool, np.bool_)):
            raise fc.InvalidParameterError("obstacle enabled", c.enabled, "True or False")
        changes["enabled"] = bool(c.enabled)
    if c.alpha is not None:
        changes["alpha"] = c.alpha
    if c.radii is not None:
        radii = _vector(c.radii, 3, "obstacle radii")
        if not np.all((radii > 0.0) & (radii <= MAX_OBSTACLE_RADIUS)):  # NaN fails too
            raise fc.InvalidParameterError(
                "obstacle radii", c.radii, f"three lengths in (0, {MAX_OBSTACLE_RADIUS:g}] m"
            )
        changes["radii"] = s.units.from_si(radii)
    if c.control_points is not None:
        changes["control_points"] = c.control_points
    s.push_params(s.params, s.obstacle.replace(**changes))


def _vector(value: Any, size: int, name: str) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        v = np.zeros(0)
    if v.shape != (size,):
        raise fc.InvalidParameterError(name, value, f"{size} numbers")
    return v


# ---------------------------------------------------------------------------------------------- solver
def update_params(s: Session, c: cmd.UpdateParams) -> None:
    changes = dict(c.changes)
    for forbidden in OWN_COMMANDS:
        if forbidden in changes:
            raise fc.InvalidParameterError("parameter", forbidden, "a field other than " + "/".join(OWN_COMMANDS))
    s.push_params(s.params.replace(**s.units.changes_from_si(s.params, changes)), s.obstacle)


def set_joint_lock(s: Session, c: cmd.SetJointLock) -> None:
    n = s.chain.n_dof
    if isinstance(c.index, bool) or not (isinstance(c.index, (int, np.integer)) and 0 <= int(c.index) < n):
        raise fc.InvalidParameterError("joint index", c.index, f"an integer in [0, {n - 1}]")
    if not isinstance(c.locked, (bool, np.bool_)):
        raise fc.InvalidParameterError("joint lock", c.locked, "True or False")
    mask = list(s.params.joint_mask or (True,) * n)
    mask[int(c.index)] = not bool(c.locked)
    s.push_params(s.params.replace(joint_mask=None if all(mask) else tuple(mask)), s.obstacle)


def reset_theta(s: Session, _: cmd.ResetTheta) -> None:
    s.arms.reset_theta()


def set_ghost(s: Session, c: cmd.SetGhost) -> None:
    if not isinstance(c.enabled, (bool, np.bool_)):
        raise fc.InvalidParameterError("ghost enabled", c.enabled, "True or False")
    if s.arms.enable(c.method, c.enabled) and c.enabled:
        s.recorder.forget(c.method)


def set_speed_limit(s: Session, c: cmd.SetSpeedLimit) -> None:
    limit = check_range("joint speed limit", c.limit, *SPEED_LIMIT_RANGE)
    s.push_params(s.params.replace(joint_speed_limit=limit), s.obstacle)


def set_joint_limits(s: Session, c: cmd.SetJointLimits) -> None:
    changes = {k: getattr(c, k) for k in ("enabled", "clamp", "gain") if getattr(c, k) is not None}
    s.set_joint_limits(s.joint_limits.replace(**changes))  # JointLimitSettings validates bools and the gain


# ---------------------------------------------------------------------------------------------- robot
SINGULAR_PRESET_NOTICE = (
    "{name}: the orange arrow is the direction the arm has lost (the filter view's weakest); drag the ball "
    "along it, {watch} swing while FI stays calm"
)
"""The notice after a singular preset: at the singular pose itself every method agrees, a move along the lost
direction is what tells them apart."""


def apply_preset(s: Session, c: cmd.ApplyPreset) -> None:
    presets = s.presets()
    if c.name not in presets:
        raise fc.InvalidParameterError("preset", c.name, "one of " + ", ".join(repr(p) for p in presets))
    s.notice = s.leave_case() or s.notice
    s.arms.teleport(presets[c.name])
    s.target_to_end_effector()
    s.recorder.clear()
    if c.name.endswith("singular"):  # say which way to drag: along the direction the arm has lost
        s.teaching.filter.set_open(True)
        watch = "watch pinv (red)" if "pinv" in s.arms.enabled_ghosts else "turn on the pinv ghost (red) and watch it"
        s.notice = SINGULAR_PRESET_NOTICE.format(name=c.name, watch=watch)
    s.reframe()


def switch_robot(s: Session, c: cmd.SwitchRobot) -> None:
    if c.label not in s.robot_choices:
        raise fc.InvalidParameterError("robot", c.label, "one of " + ", ".join(map(repr, s.robot_choices)))
    if c.label == s.robot_label and s.case.setup is None and not s.pending:
        return
    source, ee = s.robot_choices[c.label]
    label = c.label

    def install(model: Any) -> None:
        s.install(model, label)
        s.notice = f"loaded {model.name}"

    number = s.request_load(f"robot {label!r}", lambda: s.load_model(source, ee))
    s.pending = {number: install}
    s.loading = ("robot", label)
    s.notice = None  # the status panel's busy line says what loads (a notice said it a second time)


def load_case(s: Session, c: cmd.LoadCase) -> None:
    titles = s.case_titles()
    if c.name not in titles:
        raise fc.InvalidParameterError("case", c.name, "one of " + ", ".join(repr(n) for n in titles))
    name = c.name

    def job() -> tuple[Any, Any]:
        setup = case_player.build(name)
        model = s.model if setup.robot == s.model.name else s.load_model(setup.robot, None)
        return setup, model

    def start(result: tuple[Any, Any]) -> None:
        s.start_case(*result)
        s.notice = f"playing {titles[name]}: the clock restarts at t = 0"

    number = s.request_load(name, job)
    s.pending = {number: start}
    s.loading = ("case", name)
    s.notice = None  # the busy line says it


def loaded(s: Session, c: Loaded) -> None:
    """A background load finished: install it if it answers the latest request, else drop it."""
    then = s.pending.pop(c.request, None)
    if then is None:  # superseded by a newer request
        return
    s.loading = None
    if c.error is not None:
        s.notice = f"could not load {c.what}: {c.error} (still running {s.model.name})"
        return
    then(c.result)


# ---------------------------------------------------------------------------------------------- run
def set_playing(s: Session, c: cmd.SetPlaying) -> None:
    if not isinstance(c.playing, (bool, np.bool_)):
        raise fc.InvalidParameterError("playing", c.playing, "True or False")
    if c.playing and s.error is not None:
        s.notice = "press Reset to recover from the error first"
        return
    s.playing = bool(c.playing)


def step_once(s: Session, c: cmd.StepOnce) -> None:
    count = int(check_range("step count", c.count, *STEP_COUNT_RANGE))
    if s.error is not None:
        s.notice = "press Reset to recover from the error first"
        return
    for _ in range(count):
        s.step()
        if s.error is not None:
            return


def reset(s: Session, _: cmd.Reset) -> None:
    s.reset()


def restore_defaults(s: Session, _: cmd.RestoreDefaults) -> None:
    s.restore_defaults()
    s.notice = "settings restored to " + ("the case's" if s.case.setup is not None else f"{s.model.name}'s defaults")


def set_idle(s: Session, c: cmd.SetIdle) -> None:
    if not isinstance(c.idle, (bool, np.bool_)):
        raise fc.InvalidParameterError("idle", c.idle, "True or False")
    s.idle = bool(c.idle)
    if s.idle:  # every browser has left: nobody will read the gain map, stop its work
        s.teaching.sweeps.cancel()


def set_time_scale(s: Session, c: cmd.SetTimeScale) -> None:
    s.time_scale = check_range("time scale", c.scale, *TIME_SCALE_RANGE)


def refuse_typed(s: Session, c: cmd.RefuseTyped) -> None:
    """Always refuses: the status line names the box, the text and what it takes (``command_table.apply``)."""
    raise fc.InvalidParameterError(str(c.control), str(c.text)[:40], str(c.expected))


HANDLERS: dict[type, Callable[[Session, Any], None]] = {
    cmd.SetTarget: set_target,
    cmd.ResetTargetToEndEffector: reset_target,
    cmd.SetTargetSource: set_target_source,
    cmd.SetTrajectorySpeed: set_trajectory_speed,
    cmd.SetObstaclePose: set_obstacle_pose,
    cmd.UpdateObstacle: update_obstacle,
    cmd.UpdateParams: update_params,
    cmd.SetJointLock: set_joint_lock,
    cmd.ResetTheta: reset_theta,
    cmd.SetGhost: set_ghost,
    cmd.SetSpeedLimit: set_speed_limit,
    cmd.SetJointLimits: set_joint_limits,
    cmd.ApplyPreset: apply_preset,
    cmd.SwitchRobot: switch_robot,
    cmd.LoadCase: load_case,
    cmd.SetPlaying: set_playing,
    cmd.StepOnce: step_once,
    cmd.Reset: reset,
    cmd.RestoreDefaults: restore_defaults,
    cmd.SetIdle: set_idle,
    cmd.SetTimeScale: set_time_scale,
    cmd.RefuseTyped: refuse_typed,
    Loaded: loaded,
}
"""Command type -> what it does (the teaching commands are in :mod:`app.session.teach_dispatch`; both
tables together are :data:`app.session.command_table.HANDLERS`)."""
