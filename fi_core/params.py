"""Parameters of the closed loop: :class:`SimulationParams`, validated once when built, never in the hot loop.

Per-robot gains over a batch (a gain sweep): ``gamma``, ``lambda_p``, ``lambda_o``, ``dls_delta`` and
``dls_w0`` each take either one scalar (shared by every robot) or a 1-D array of shape (B,), one value per
robot of a batch simulation whose configuration has shape (B, n). Every array field must have the same B,
and :class:`~fi_core.Simulation` checks that B matches its batch. Element i of such a batch computes
what a single-robot simulation with the scalars ``gamma[i]``, ``lambda_p[i]``... computes, to ~1e-11 per step
(the batch's exact step rounds differently; tests check 1e-9 over whole runs).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from fi_core.exceptions import InvalidParameterError, ShapeError
from fi_core.filtered_inverse import GAMMA_MAX, INTEGRATORS, LAWS
from fi_core.joint_limits import JointLimits
from fi_core.obstacle import Obstacle
from fi_core.task import TASKS
from fi_core.validation import check_array, check_choice, check_gain, check_scalar

METHODS = ("fi", "pinv", "dls", "transpose")
LAMBDA_MAX = 1e3
"""Largest tracking gain accepted, 1/s: with the default dt = 1 ms, Euler on q needs Lambda dt < 2."""


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class SimulationParams:
    """Everything a user can tune. Immutable: build a new one with ``dataclasses.replace``.

    Units are SI. The FI gain scales with the square of lengths: the paper's Gamma = I with lengths in
    cm corresponds to Gamma = 1e4 I with lengths in m for the position rows.
    """

    method: str = "fi"
    """One of ``METHODS``."""
    law: str = "composite"
    """FI update law, one of ``LAWS`` (eqs. 18, 14, 16)."""
    gamma: float | np.ndarray = 1e4
    """FI update gain Gamma, 1/(s m^2): a scalar in (0, 1e12], an (n_active, n_active) SPD matrix, or (B,)
    scalars, one per robot of a batch (see the module docstring)."""
    integrator: str = "auto"
    """How Theta is integrated over a step, one of ``INTEGRATORS`` (see ``filtered_inverse``)."""
    modified: bool = True
    """FI only: ``u = Theta Theta^T K^T v`` (eq. 21) when True, the plain ``u = Theta v`` when False."""
    task: str = "position"
    """"position" (3 rows or ``position_axes``) or "pose" (position + unit-quaternion orientation)."""
    position_axes: tuple[int, ...] = (0, 1, 2)
    """Position rows tracked by the "position" task, e.g. ``(0, 1)`` for a planar arm in xy."""
    lambda_p: float | np.ndarray = 5.0
    """Position gain Lambda_p, 1/s, in (0, LAMBDA_MAX]; a scalar or (B,) over a batch."""
    lambda_o: float | np.ndarray = 5.0
    """Orientation gain Lambda_o, 1/s, in (0, LAMBDA_MAX]; a scalar or (B,) over a batch."""
    dls_delta: float | np.ndarray = 0.03
    """DLS maximum damping lambda^2, m^2 (the paper's 300 cm^2), in [0, 1e12]; a scalar or (B,)."""
    dls_w0: float | np.ndarray = 1e-3
    """DLS manipulability threshold w0, a scalar or (B,) in [0, 1e12], on w = sqrt(det(K K^T)) of the task
    rows K (never of K_+ with the obstacle row): m^3 for a 3-D position or pose task (the paper's 10^3 cm^3),
    m^2 for a planar 2-row task."""
    transpose_alpha: float = 10.0
    """Gain of the transpose law, 1/(s m^2)."""
    obstacle: Obstacle | None = None
    """Obstacle objective (eqs. 36-37) added as an extra row of the task, or None."""
    joint_mask: tuple[bool, ...] | None = None
    """Per actuated joint, True to control it, False to lock it; None = all active."""
    joint_speed_limit: float | None = None
    """If set, u is scaled down uniformly so that max |u_i| <= this (rad/s or m/s)."""
    joint_limits: JointLimits | None = None
    """Joint-limit objective f_l (``fi_core.joint_limits``) added as one more row after the task rows and
    the obstacle row (eqs. 23-25), for every method; None = no limit row. Its n must be the chain's."""
    joint_limit_clamp: bool = False
    """If True, after the speed limit, every component of u that would carry a joint past its limit within
    the step is clipped (``clamp_velocity``, mode "clip"): the hard guarantee. Needs ``joint_limits``."""

    def __post_init__(self) -> None:
        check_choice("method", self.method, METHODS)
        check_choice("law", self.law, LAWS)
        check_choice("integrator", self.integrator, INTEGRATORS)
        check_choice("task", self.task, TASKS)
        if not isinstance(self.modified, (bool, np.bool_)):
            raise InvalidParameterError("modified", self.modified, "True or False")
        try:
            axes = tuple(self.position_axes)
        except TypeError:
            axes = ()
        if (
            not axes
            or len(set(axes)) != len(axes)
            or any(isinstance(a, bool) or not isinstance(a, (int, np.integer)) or a not in (0, 1, 2) for a in axes)
        ):
            raise InvalidParameterError("position_axes", self.position_axes, "distinct axes among 0, 1, 2")
        axes = tuple(int(a) for a in axes)
        object.__setattr__(self, "position_axes", axes)
        if np.ndim(self.gamma) == 1:
            object.__setattr__(self, "gamma", _per_robot("gamma", self.gamma, GAMMA_MAX, low_inclusive=False))
        elif np.ndim(self.gamma) == 0:
            object.__setattr__(self, "gamma", check_gain("gamma", self.gamma, 1, high=GAMMA_MAX))
        else:
            size = np.shape(self.gamma)[0]
            object.__setattr__(self, "gamma", check_gain("gamma", self.gamma, size, high=GAMMA_MAX))
        for name, high, low_inclusive in _PER_ROBOT_FIELDS[1:]:
            value = getattr(self, name)
            if np.ndim(value) == 0:
                value = check_scalar(name, value, low=0.0, high=high, low_inclusive=low_inclusive)
            else:
                value = _per_robot(name, value, high, low_inclusive)
            object.__setattr__(self, name, value)
        sizes = {name: len(getattr(self, name)) for name in self.per_robot_fields}
        if len(set(sizes.values())) > 1:
            raise InvalidParameterError(
                "per-robot gains", sizes, "arrays of one common length B (one value per robot of the batch)"
            )
        object.__setattr__(
            self,
            "transpose_alpha",
            check_scalar("transpose_alpha", self.transpose_alpha, low=0.0, high=1e12, low_inclusive=False),
        )
        if self.obstacle is not None and not isinstance(self.obstacle, Obstacle):
            raise InvalidParameterError("obstacle", self.obstacle, "an fi_core.Obstacle or None")
        if self.joint_mask is not None:
            try:
                mask = tuple(self.joint_mask)
            except TypeError:
                mask = (None,)
            if not all(isinstance(b, (bool, np.bool_)) or b in (0, 1) for b in mask):
                raise InvalidParameterError("joint_mask", self.joint_mask, "a sequence of booleans (True = active)")
            object.__setattr__(self, "joint_mask", tuple(bool(b) for b in mask))
        if self.joint_limits is not None and not isinstance(self.joint_limits, JointLimits):
            raise InvalidParameterError("joint_limits", self.joint_limits, "an fi_core.JointLimits or None")
        if not isinstance(self.joint_limit_clamp, (bool, np.bool_)):
            raise InvalidParameterError("joint_limit_clamp", self.joint_limit_clamp, "True or False")
        if self.joint_limit_clamp and self.joint_limits is None:
            raise InvalidParameterError(
                "joint_limit_clamp", True, "False, or True together with joint_limits (the limits to clamp at)"
            )
        if self.joint_speed_limit is not None:
            object.__setattr__(
                self,
                "joint_speed_limit",
                check_scalar("joint_speed_limit", self.joint_speed_limit, low=0.0, low_inclusive=False),
            )

    @property
    def per_robot_fields(self) -> tuple[str, ...]:
        """Names of the fields given as (B,) arrays (one value per robot), in declaration order."""
        return tuple(
            name
            for name, _, _ in _PER_ROBOT_FIELDS
            if isinstance(getattr(self, name), np.ndarray) and getattr(self, name).ndim == 1
        )

    @property
    def batch_size(self) -> int | None:
        """B when some gain is given per robot, else None."""
        fields = self.per_robot_fields
        return len(getattr(self, fields[0])) if fields else None

    def robot(self, i: int) -> SimulationParams:
        """The scalar parameters of robot i of a batch with per-robot gains (e.g. to rerun one alone)."""
        changes = {name: float(getattr(self, name)[i]) for name in self.per_robot_fields}
        return dataclasses.replace(self, **changes) if changes else self

    @property
    def task_dim(self) -> int:
        """Rows m of the task Jacobian K (without the obstacle row)."""
        return 6 if self.task == "pose" else len(self.position_axes)

    @property
    def augmented_dim(self) -> int:
        """Rows m_e of K_+: the task rows, then one for the obstacle and one for the joint limits if set."""
        return self.task_dim + (self.obstacle is not None) + (self.joint_limits is not None)

    def replace(self, **changes) -> SimulationParams:
        """A validated copy with some fields changed."""
        names = {f.name for f in dataclasses.fields(self)}
        for key in changes:
            if key not in names:
                raise InvalidParameterError("parameter name", key, "one of " + ", ".join(sorted(names)))
        return dataclasses.replace(self, **changes)


_PER_ROBOT_FIELDS = (
    # (name, upper bound, lower bound 0 excluded?)
    ("gamma", GAMMA_MAX, False),
    ("lambda_p", LAMBDA_MAX, False),
    ("lambda_o", LAMBDA_MAX, False),
    ("dls_delta", 1e12, True),
    ("dls_w0", 1e12, True),
)


def _per_robot(name: str, value, high: float, low_inclusive: bool) -> np.ndarray:
    """A (B,) array of per-robot values, finite, in (0 or [0, high]; read-only."""
    interval = ("[" if low_inclusive else "(") + f"0, {high:g}]"
    arr = check_array(name, value)
    if arr.ndim != 1 or arr.size == 0:
        raise ShapeError(name, arr.shape, "(B,): one value per robot of the batch, or a scalar")
    bad = (arr > high) | ((arr < 0.0) if low_inclusive else (arr <= 0.0))
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise InvalidParameterError(f"{name}[{i}]", float(arr[i]), f"a finite number in {interval}")
    arr.setflags(write=False)
    return arr
