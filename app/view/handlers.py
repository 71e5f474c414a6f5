"""GUI handlers: named functions that turn a control's raw value into a command (no viser, no state).

Each function takes the value a control produced (a slider's number, a dropdown's label, a gizmo's pose)
and returns one :mod:`app.session.commands` command; the panel and the scene submit it. They never touch
the session (the runner thread is its only writer), so they are safe from viser's thread pool, and tests
call them directly (including the gizmo handlers, which only a browser can trigger).

Bad values are not checked here: the session validates every command and reports a rejected one on the
status line. Conversions never raise either (``10 ** 1e9`` becomes inf, garbage becomes NaN, which the
session then rejects).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from app.session import commands as cmd

METHOD_CHOICES: dict[str, tuple[str, str]] = {
    "FI composite (eq. 18)": ("fi", "composite"),
    "FI right (eq. 14)": ("fi", "right"),
    "FI left (eq. 16)": ("fi", "left"),
    "DLS": ("dls", "composite"),
    "pinv": ("pinv", "composite"),
    "transpose": ("transpose", "composite"),
}
"""Solver dropdown label -> (``SimulationParams.method``, ``law``)."""
TASK_CHOICES = {"position only": "position", "full pose": "pose"}
CONTROL_POINT_CHOICES = {"end-effector": "ee", "joints": "joints", "points along links": "links"}


def method_choice(method: str, law: str) -> str:
    """The Solver dropdown label of (method, law)."""
    for label, value in METHOD_CHOICES.items():
        if value == (method, law) or (method != "fi" and value[0] == method):
            return label
    return next(iter(METHOD_CHOICES))


def label_of(choices: dict[str, Any], value: Any) -> str:
    """The dropdown label whose value is ``value`` (the first label if none)."""
    return next((k for k, v in choices.items() if v == value), next(iter(choices)))


def pow10(exponent: Any) -> float:
    """10 ** exponent as a float; inf/nan instead of raising on overflow or garbage."""
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            return float(np.power(10.0, float(exponent)))
    except (TypeError, ValueError):
        return float("nan")


def number(value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return float("nan")


def vector(value: Sequence[float], size: int) -> tuple[float, ...]:
    try:
        out = tuple(float(x) for x in value)
    except (TypeError, ValueError):
        return (float("nan"),) * size
    return out if len(out) == size else (float("nan"),) * size


# --------------------------------------------------------------------------- Robot folder
def robot(label: str) -> cmd.SwitchRobot:
    """Robot dropdown: one of its labels (the session refuses anything else)."""
    return cmd.SwitchRobot(str(label))


def joint_lock(index: int, locked: bool) -> cmd.SetJointLock:
    return cmd.SetJointLock(int(index), locked)


def preset(name: str) -> cmd.ApplyPreset:
    """ "Go to preset" button with the preset dropdown's value (e.g. "shoulder singular")."""
    return cmd.ApplyPreset(str(name))


def reset_pose() -> cmd.ApplyPreset:
    """ "Reset pose": back to the robot's default configuration, target on the end-effector."""
    return cmd.ApplyPreset("default")


# --------------------------------------------------------------------------- Task folder
def task(label: str) -> cmd.UpdateParams:
    return cmd.UpdateParams.of(task=TASK_CHOICES.get(label, label))


def lambda_p(value: float) -> cmd.UpdateParams:
    """Lambda_p, 1/s."""
    return cmd.UpdateParams.of(lambda_p=number(value))


def lambda_o(value: float) -> cmd.UpdateParams:
    """Lambda_o, 1/s."""
    return cmd.UpdateParams.of(lambda_o=number(value))


def target_source(name: str) -> cmd.SetTargetSource:
    """Target dropdown: the source name of its label ("drag", a trajectory or a case)."""
    return cmd.SetTargetSource(str(name))


def trajectory_speed(value: float) -> cmd.SetTrajectorySpeed:
    return cmd.SetTrajectorySpeed(number(value))


def reset_target() -> cmd.ResetTargetToEndEffector:
    return cmd.ResetTargetToEndEffector()


def target_moved(position: Sequence[float], wxyz: Sequence[float]) -> cmd.SetTarget:
    """The target gizmo was dragged (browser only): the new reference pose, m."""
    return cmd.SetTarget(vector(position, 3), vector(wxyz, 4))  # type: ignore[arg-type]


# --------------------------------------------------------------------------- Solver folder
def method(label: str) -> cmd.UpdateParams:
    m, law = METHOD_CHOICES.get(label, (str(label), "composite"))
    return cmd.UpdateParams.of(method=m, law=law)


def gamma(value: float) -> cmd.UpdateParams:
    """Gamma, 1/(s m^2): its value box, and its log slider through :class:`app.view.log_control.LogControl`."""
    return cmd.UpdateParams.of(gamma=number(value))


def modified(enabled: bool) -> cmd.UpdateParams:
    """ "Modified law (eq. 21)" checkbox: u = Theta Theta^T K^T v instead of u = Theta v."""
    return cmd.UpdateParams.of(modified=enabled)


def reset_theta() -> cmd.ResetTheta:
    return cmd.ResetTheta()


def dls_delta(value: float) -> cmd.UpdateParams:
    """DLS delta (maximum damping lambda^2), m^2."""
    return cmd.UpdateParams.of(dls_delta=number(value))


def dls_w0(value: float) -> cmd.UpdateParams:
    """DLS w0 (m^3, or m^2 for a planar task): its value box and its log slider (``LogControl``)."""
    return cmd.UpdateParams.of(dls_w0=number(value))


def ghost(method_name: str, enabled: bool) -> cmd.SetGhost:
    return cmd.SetGhost(str(method_name), enabled)


# --------------------------------------------------------------------------- Obstacle folder
def obstacle_enabled(enabled: bool) -> cmd.UpdateObstacle:
    return cmd.UpdateObstacle(enabled=enabled)


def obstacle_alpha(value: float) -> cmd.UpdateObstacle:
    """alpha_f: its value box and its log slider (``LogControl``)."""
    return cmd.UpdateObstacle(alpha=number(value))


def obstacle_radii(radii: Sequence[float]) -> cmd.UpdateObstacle:
    """Ellipsoid semi-axes (x, y, z in the obstacle frame), m."""
    return cmd.UpdateObstacle(radii=vector(radii, 3))  # type: ignore[arg-type]


def control_points(label: str) -> cmd.UpdateObstacle:
    return cmd.UpdateObstacle(control_points=CONTROL_POINT_CHOICES.get(label, str(label)))


def obstacle_moved(position: Sequence[float], wxyz: Sequence[float]) -> cmd.SetObstaclePose:
    """The obstacle gizmo was dragged (browser only): position = mu, orientation = R_f."""
    return cmd.SetObstaclePose(vector(position, 3), vector(wxyz, 4))  # type: ignore[arg-type]


# --------------------------------------------------------------------------- Joint limits folder
def joint_limits_enabled(enabled: bool) -> cmd.SetJointLimits:
    """Respect joint limits: the objective row of K_+ for every arm (``app.session.joint_limits``)."""
    return cmd.SetJointLimits(enabled=enabled)


def joint_limits_clamp(enabled: bool) -> cmd.SetJointLimits:
    """Also clamp joint velocities at the limits."""
    return cmd.SetJointLimits(clamp=enabled)


def joint_limits_gain_exponent(exponent: float) -> cmd.SetJointLimits:
    """alpha_l slider, log scale: alpha_l = 10 ** exponent."""
    return cmd.SetJointLimits(gain=pow10(exponent))


# --------------------------------------------------------------------------- Simulation folder
def play_pause(playing_now: bool) -> cmd.SetPlaying:
    """Play/pause button: the opposite of what the latest frame shows."""
    return cmd.SetPlaying(not playing_now)


def step() -> cmd.StepOnce:
    return cmd.StepOnce(1)


def reset() -> cmd.Reset:
    return cmd.Reset()


def restore_defaults() -> cmd.RestoreDefaults:
    """ "Restore defaults": every setting back to the robot's (or the case's) defaults, then Reset."""
    return cmd.RestoreDefaults()


def time_scale(value: float) -> cmd.SetTimeScale:
    return cmd.SetTimeScale(number(value))


def speed_limit(value: float) -> cmd.SetSpeedLimit:
    """Joint speed limit of every displayed arm, rad/s."""
    return cmd.SetSpeedLimit(number(value))
