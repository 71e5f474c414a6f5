"""The closed loop of section 5: kinematic control ``q_dot = u`` (eq. 29) driven by one of the laws.

One :meth:`Simulation.step` does, at time t with state (q, Theta):

1. forward kinematics and the geometric Jacobian at the end-effector point;
2. the task: K (position rows, optionally a subset of axes, or the full pose) and
   ``v = r_dot + Lambda e`` (eqs. 11, 35);
3. with an obstacle, the augmentation ``K_+ = [K; K_f]``, ``v_+ = [v; -f]`` (eqs. 23-25);
4. the method: FI (Theta advanced over dt with K frozen, then ``u = Theta Theta^T K^T v``, eq. 21, using the
   updated Theta), pinv, DLS (its damping schedule reads the manipulability of the task rows K, never of
   K_+) or the transpose; this u, before the joint speed limit, is ``Snapshot.u_command``;
5. ``q <- q + dt u`` on the unlocked joints.

The returned :class:`Snapshot` describes the instant t (q(t), u(t), errors at t); the state then holds t + dt.
If anything non-finite would be produced the step raises :class:`NumericalError` and the state is unchanged.

Everything broadcasts over leading batch axes of q (many robots, one reference and one parameter set).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from fi_core import control, quaternion
from fi_core import obstacle as obstacle_mod
from fi_core import task as task_mod
from fi_core.chain import Chain
from fi_core.exceptions import InvalidParameterError, NumericalError, ShapeError
from fi_core.filtered_inverse import GAMMA_MAX, INTEGRATORS, LAWS, integrate_theta
from fi_core.obstacle import Obstacle
from fi_core.reference import Reference, StaticPose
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
    """FI update gain Gamma: scalar in (0, 1e12] or SPD matrix over the active joints, 1/(s m^2)."""
    integrator: str = "auto"
    """How Theta is integrated over a step, one of ``INTEGRATORS`` (see ``filtered_inverse``)."""
    modified: bool = True
    """FI only: ``u = Theta Theta^T K^T v`` (eq. 21) when True, the plain ``u = Theta v`` when False."""
    task: str = "position"
    """"position" (3 rows or ``position_axes``) or "pose" (position + unit-quaternion orientation)."""
    position_axes: tuple[int, ...] = (0, 1, 2)
    """Position rows tracked by the "position" task, e.g. ``(0, 1)`` for a planar arm in xy."""
    lambda_p: float = 5.0
    """Position gain Lambda_p, 1/s, in (0, 1e4]."""
    lambda_o: float = 5.0
    """Orientation gain Lambda_o, 1/s, in (0, 1e4]."""
    dls_delta: float = 0.03
    """DLS maximum damping lambda^2, m^2 (the paper's 300 cm^2)."""
    dls_w0: float = 1e-3
    """DLS manipulability threshold w0 on w = sqrt(det(K K^T)) of the task rows K (never of K_+ with the
    obstacle row): m^3 for a 3-D position or pose task (the paper's 10^3 cm^3), m^2 for a planar 2-row task."""
    transpose_alpha: float = 10.0
    """Gain of the transpose law, 1/(s m^2)."""
    obstacle: Obstacle | None = None
    """Obstacle objective (eqs. 36-37) added as an extra row of the task, or None."""
    joint_mask: tuple[bool, ...] | None = None
    """Per actuated joint, True to control it, False to lock it; None = all active."""
    joint_speed_limit: float | None = None
    """If set, u is scaled down uniformly so that max |u_i| <= this (rad/s or m/s)."""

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
        if np.ndim(self.gamma) == 0:
            object.__setattr__(self, "gamma", check_gain("gamma", self.gamma, 1, high=GAMMA_MAX))
        else:
            size = np.shape(self.gamma)[0]
            object.__setattr__(self, "gamma", check_gain("gamma", self.gamma, size, high=GAMMA_MAX))
        for name in ("lambda_p", "lambda_o"):
            value = check_scalar(name, getattr(self, name), low=0.0, high=LAMBDA_MAX, low_inclusive=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "dls_delta", check_scalar("dls_delta", self.dls_delta, low=0.0, high=1e12))
        object.__setattr__(self, "dls_w0", check_scalar("dls_w0", self.dls_w0, low=0.0, high=1e12))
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
        if self.joint_speed_limit is not None:
            object.__setattr__(
                self,
                "joint_speed_limit",
                check_scalar("joint_speed_limit", self.joint_speed_limit, low=0.0, low_inclusive=False),
            )

    @property
    def task_dim(self) -> int:
        """Rows m of the task Jacobian K (without the obstacle row)."""
        return 6 if self.task == "pose" else len(self.position_axes)

    def replace(self, **changes) -> SimulationParams:
        """A validated copy with some fields changed."""
        names = {f.name for f in dataclasses.fields(self)}
        for key in changes:
            if key not in names:
                raise InvalidParameterError("parameter name", key, "one of " + ", ".join(sorted(names)))
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class ControlPoints:
    """Points fixed on links where the obstacle objective is evaluated."""

    links: tuple[int, ...]
    """(P,) link indices in the chain."""
    points: np.ndarray
    """(P, 3) coordinates in each link's frame, m."""

    def __post_init__(self) -> None:
        pts = check_array("control points", self.points, (3,)).reshape(-1, 3)
        links = tuple(self.links)
        if any(isinstance(i, bool) or not isinstance(i, (int, np.integer)) for i in links):
            raise InvalidParameterError("control point links", self.links, "link indices (int)")
        if len(links) != len(pts) or not links:
            raise InvalidParameterError("control points", (links, pts.shape), "one point per link, at least one")
        object.__setattr__(self, "links", tuple(int(i) for i in links))
        object.__setattr__(self, "points", pts)


CONTROL_POINT_MODES = ("ee", "joints", "links")


def _point3(name: str, value) -> np.ndarray:
    arr = check_array(name, value, (3,))
    if arr.shape != (3,):
        raise ShapeError(name, arr.shape, "(3,)")
    return arr


def make_control_points(
    chain: Chain, mode: str, ee_link: int, ee_point: np.ndarray, per_link: int = 3
) -> ControlPoints:
    """Control points for the obstacle objective.

    Args:
        chain: The chain.
        mode: "ee" (the end-effector point only, as in the paper's Fig. 9a), "joints" (every actuated
            joint's origin and the end-effector) or "links" (those plus ``per_link`` points evenly spaced
            along each segment between consecutive joints, as in Fig. 9b).
        ee_link: Link index of the end-effector.
        ee_point: (3,) end-effector point in that link's frame.
        per_link: Intermediate points per segment for "links".
    """
    check_choice("control point mode", mode, CONTROL_POINT_MODES)
    ee_link = chain.link_index(ee_link)
    if isinstance(per_link, bool) or not isinstance(per_link, (int, np.integer)) or per_link < 0:
        raise InvalidParameterError("per_link", per_link, "a non-negative integer")
    ee_point = _point3("ee_point", ee_point)
    if mode == "ee":
        return ControlPoints((ee_link,), ee_point[None])
    # The moved frame of actuated joint k is the child link of that joint, up to fixed offsets: use
    # each actuated joint's child link origin, which lies on the joint.
    links, points = [], []
    joint_links = [chain.link_index(j.child) for j in chain.joints if j.joint_type != "fixed"]
    joint_links = [i for i in joint_links if i <= ee_link]
    anchors = [(i, np.zeros(3)) for i in joint_links] + [(ee_link, ee_point)]
    for i, p in anchors:
        links.append(i)
        points.append(p)
    if mode == "links":
        # A point along the segment from anchor a to anchor b is fixed in a's link when b's position is
        # constant in a's frame, i.e. when no actuated joint lies between them other than b's own.
        q0 = np.zeros(chain.n_dof)
        state = chain.forward(q0)
        for (ia, pa), (ib, pb) in zip(anchors[:-1], anchors[1:], strict=True):
            T_a = state.T_world_link[ia]
            T_b = state.T_world_link[ib]
            pb_world = T_b[:3, :3] @ pb + T_b[:3, 3]
            pb_in_a = T_a[:3, :3].T @ (pb_world - T_a[:3, 3])
            for s in np.arange(1, per_link + 1) / (per_link + 1):
                links.append(ia)
                points.append(pa + s * (pb_in_a - pa))
    return ControlPoints(tuple(links), np.array(points))


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class Snapshot:
    """The closed loop at one instant t. Derived diagnostics are computed on first access (the hot loop
    does not pay for what nobody reads)."""

    t: float
    """Time, s."""
    q: np.ndarray
    """(..., n) joint positions."""
    q_dot: np.ndarray
    """(..., n) joint velocities applied over the step, rad/s (m/s for prismatic joints): u after the joint
    speed limit, zero on locked joints."""
    u_command: np.ndarray
    """(..., n_active) the law's joint velocity u *before* the joint speed limit, rad/s (m/s for prismatic
    joints), over the active joints ``Simulation.active``: what the method asked for (pinv's speed explodes
    near a singularity even when the limit keeps q_dot bounded). Equal to ``q_dot[..., active]`` when no
    limit is set or it is not reached."""
    position: np.ndarray
    """(..., 3) end-effector position p, m."""
    rotation: np.ndarray = field(repr=False)
    """(..., 3, 3) end-effector orientation ``R_world_ee``."""
    position_ref: np.ndarray
    """(3,) reference position p_d."""
    quat_ref: np.ndarray
    """(4,) reference orientation phi_d."""
    position_error: np.ndarray
    """(..., 3) e_p = p_d - p over all three axes."""
    f: np.ndarray
    """(...) obstacle objective (0 without obstacle)."""
    method: str
    """The method that produced q_dot."""
    K: np.ndarray = field(repr=False)
    """(..., m, n_active) task Jacobian (without the obstacle row)."""
    theta: np.ndarray | None = field(repr=False)
    """(..., n_active, m_e) FI estimate after the step (None for the baselines)."""
    K_aug: np.ndarray = field(repr=False)
    """(..., m_e, n_active) the Jacobian that was inverted (K_+ with an obstacle, else K)."""
    quat_given: np.ndarray | None = field(default=None, repr=False)
    """Internal: phi when the step already computed it (pose task)."""

    @classmethod
    def _make(cls, **fields) -> Snapshot:
        # The hot loop's constructor: a frozen dataclass __init__ pays one object.__setattr__ per field
        # (a tenth of a whole step); every field is given here, so fill the instance dict directly.
        snap = object.__new__(cls)
        snap.__dict__.update(fields)
        return snap

    @cached_property
    def quat(self) -> np.ndarray:
        """(..., 4) end-effector orientation phi, wxyz, signed so that ``phi_d . phi >= 0``."""
        if self.quat_given is not None:
            return self.quat_given
        return _signed_quat(self.rotation, self.quat_ref)

    @cached_property
    def orientation_error(self) -> np.ndarray:
        """(..., 3) e_o of eq. (34)."""
        return quaternion.orientation_error(self.quat_ref, self.quat)

    @cached_property
    def position_error_norm(self) -> np.ndarray:
        """||e_p||, m."""
        return np.linalg.norm(self.position_error, axis=-1)

    @cached_property
    def orientation_error_norm(self) -> np.ndarray:
        """||e_o|| (= sin of half the angle error)."""
        return np.linalg.norm(self.orientation_error, axis=-1)

    @cached_property
    def joint_speed(self) -> np.ndarray:
        """||q_dot||."""
        return np.linalg.norm(self.q_dot, axis=-1)

    @cached_property
    def manipulability(self) -> np.ndarray:
        """(...) w = sqrt(det(K K^T)) of the task Jacobian K (without the obstacle row): the w that DLS's
        damping schedule compares with ``dls_w0``. Units: m^3 for a 3-D position or pose task (the
        orientation rows are dimensionless), m^2 for a planar 2-row task (m^k for k position rows)."""
        if self.K.shape[-1] == 0:
            return np.zeros(self.K.shape[:-2])
        return control.manipulability(self.K)

    @cached_property
    def sigma_min(self) -> np.ndarray:
        """Smallest singular value of the task Jacobian (0 when it has fewer columns than rows)."""
        if self.K.shape[-1] < self.K.shape[-2]:
            return np.zeros(self.K.shape[:-2])
        return control.singular_values(self.K)[..., -1]

    @cached_property
    def residual(self) -> np.ndarray | None:
        """||K_+ Theta - I||_F for FI (how far Theta is from a right inverse); None for the baselines."""
        if self.theta is None:
            return None
        m = self.K_aug.shape[-2]
        return np.linalg.norm(self.K_aug @ self.theta - np.eye(m), axis=(-2, -1))


def _signed_quat(R: np.ndarray, quat_ref: np.ndarray) -> np.ndarray:
    # phi and -phi are the same rotation; pick the one that makes the error quaternion's scalar part
    # phi_d . phi non-negative, so that e_o (eq. 34) turns the short way round.
    quat = quaternion.from_matrix(R)
    if quat.ndim == 1:
        return -quat if quat @ quat_ref < 0 else quat
    return quat * np.where(quat @ quat_ref < 0, -1.0, 1.0)[..., None]


class Simulation:
    """Closed-loop kinematic control of a chain's end-effector point.

    Knows nothing of threads or GUIs: one owner calls :meth:`step` and the setters.

    Args:
        chain: The kinematic chain.
        params: Initial parameters.
        reference: Target trajectory; default: a static pose at the end-effector's initial pose.
        q0: (..., n) initial configuration (default zeros); a leading batch axis simulates many robots.
        ee_link: End-effector link (name or index; default the chain's last link).
        ee_point: (3,) controlled point in the end-effector link frame, m (default its origin).
        control_points: Where the obstacle objective is evaluated (default the end-effector point).
    """

    def __init__(
        self,
        chain: Chain,
        params: SimulationParams | None = None,
        reference: Reference | None = None,
        q0: np.ndarray | None = None,
        ee_link: str | int | None = None,
        ee_point: np.ndarray | None = None,
        control_points: ControlPoints | None = None,
    ) -> None:
        self.chain = chain
        self.ee_index = chain.link_index(len(chain.link_names) - 1 if ee_link is None else ee_link)
        self.ee_point = np.zeros(3) if ee_point is None else _point3("ee_point", ee_point)
        self._q0 = np.zeros(chain.n_dof) if q0 is None else chain.check_q(q0, "q0")
        self._params = SimulationParams() if params is None else params
        self._check_params(self._params)
        self.control_points = ControlPoints((self.ee_index,), self.ee_point[None])
        if control_points is not None:
            self.set_control_points(control_points)
        self._ee_point_or_none = self.ee_point if np.any(self.ee_point) else None
        self.reset()
        self._reference = self.current_pose()
        if reference is not None:
            self.set_reference(reference)

    # ------------------------------------------------------------------ state
    @property
    def params(self) -> SimulationParams:
        return self._params

    @property
    def reference(self) -> Reference:
        return self._reference

    @property
    def t(self) -> float:
        return self._t

    @property
    def q(self) -> np.ndarray:
        """(..., n) current configuration (a copy)."""
        return self._q.copy()

    @property
    def theta(self) -> np.ndarray:
        """(..., n_active, m_e) current FI estimate (a copy)."""
        return self._theta.copy()

    @property
    def active(self) -> np.ndarray:
        """Indices of the unlocked joints."""
        return self._active

    def reset(self, q0: np.ndarray | None = None) -> None:
        """Back to t = 0, q = q0 (default: the initial configuration) and Theta = 0."""
        if q0 is not None:
            self._q0 = self.chain.check_q(q0, "q0")
        self._t = 0.0
        self._q = self._q0.copy()
        self._reset_theta()

    def set_q(self, q: np.ndarray) -> None:
        """Teleport the robot to q (e.g. a singular preset) keeping t and Theta (same batch shape)."""
        q = self.chain.check_q(q)
        if q.shape != self._q.shape:
            raise ShapeError("q", q.shape, str(self._q.shape))
        self._q = q

    def reset_theta(self) -> None:
        """Theta = 0 (the paper's initial condition)."""
        self._reset_theta()

    def set_reference(self, reference: Reference) -> None:
        """Replace the target trajectory (sampled from the current t on)."""
        if not hasattr(reference, "sample"):
            raise InvalidParameterError("reference", reference, "an object with sample(t)")
        self._reference = reference

    def set_control_points(self, control_points: ControlPoints) -> None:
        """Replace where the obstacle objective is evaluated."""
        if not isinstance(control_points, ControlPoints):
            raise InvalidParameterError("control_points", control_points, "a ControlPoints (see make_control_points)")
        for i in control_points.links:
            self.chain.link_index(i)
        self.control_points = control_points

    def set_params(self, params: SimulationParams) -> None:
        """Swap the parameters atomically; Theta is kept unless its shape changes (then it restarts at 0)."""
        self._check_params(params)
        old = self._params
        self._params = params
        if self._theta_shape(params) != self._theta.shape or self._active_of(params).tolist() != self._active.tolist():
            self._reset_theta()
        elif params.method == "fi" and old.method != "fi":
            self._reset_theta()

    def current_pose(self) -> StaticPose:
        """A static target at the end-effector's current pose (the first robot's, for a batch)."""
        T = self.chain.forward(self._q).link_frames([self.ee_index]).reshape(-1, 4, 4)[0]
        p = T[:3, :3] @ self.ee_point + T[:3, 3]
        return StaticPose(p, quaternion.from_matrix(T[:3, :3]))

    # ------------------------------------------------------------------ internals
    def _check_params(self, params: SimulationParams) -> None:
        if not isinstance(params, SimulationParams):
            raise InvalidParameterError("params", params, "a SimulationParams")
        if params.joint_mask is not None and len(params.joint_mask) != self.chain.n_dof:
            raise InvalidParameterError(
                "joint_mask",
                params.joint_mask,
                f"{self.chain.n_dof} booleans, one per joint of " + ", ".join(self.chain.actuated_joint_names),
            )
        n_active = len(self._active_of(params))
        if np.ndim(params.gamma) == 2 and np.shape(params.gamma)[0] != n_active:
            raise InvalidParameterError(
                "gamma", params.gamma, f"a scalar or a ({n_active}, {n_active}) matrix (one row per active joint)"
            )

    def _active_of(self, params: SimulationParams) -> np.ndarray:
        if params.joint_mask is None:
            return np.arange(self.chain.n_dof)
        return np.flatnonzero(np.array(params.joint_mask, dtype=bool))

    def _theta_shape(self, params: SimulationParams) -> tuple[int, ...]:
        m = params.task_dim + (1 if params.obstacle is not None else 0)
        return self._q.shape[:-1] + (len(self._active_of(params)), m)

    def _reset_theta(self) -> None:
        self._active = self._active_of(self._params)
        self._all_active = len(self._active) == self.chain.n_dof
        self._zero_f = np.zeros(self._q.shape[:-1])
        self._theta = np.zeros(self._theta_shape(self._params))

    # ------------------------------------------------------------------ the loop
    def step(self, dt: float) -> Snapshot:
        """Advance the closed loop by ``dt`` seconds; see the module docstring.

        Raises:
            InvalidParameterError: dt not in (0, 1].
            NumericalError: a non-finite value would be produced (state unchanged).
        """
        if type(dt) is not float or not (0.0 < dt <= 1.0):  # also catches NaN; full checks off the fast path
            dt = check_scalar("dt", dt, low=0.0, high=1.0, low_inclusive=False)
        prm = self._params
        ref = self._reference.sample(self._t)
        q = self._q
        active = self._active
        state = self.chain.forward(q)
        p, R_ee, J_lin, J_ang = self.chain.point_kinematics(state, self.ee_index, self._ee_point_or_none)
        if not self._all_active:
            J_lin, J_ang = J_lin.take(active, axis=-1), J_ang.take(active, axis=-1)  # (..., 3, n_active)
        e_p = ref.position - p
        quat = e_o = None
        if prm.task == "pose":
            quat = _signed_quat(R_ee, ref.quat)
            e_o = quaternion.orientation_error(ref.quat, quat)  # eq. (34)
        K, v = task_mod.compute_task(
            prm.task, prm.position_axes, J_lin, J_ang, e_p, e_o, ref.velocity, ref.omega, prm.lambda_p, prm.lambda_o
        )  # eqs. (11), (35)
        f = self._zero_f
        K_aug, v_aug = K, v
        if prm.obstacle is not None:
            cp = self.control_points
            pc, Jc = self.chain.point_jacobians(state, cp.links, cp.points)
            f, K_f = obstacle_mod.objective(prm.obstacle, pc, Jc[..., :3, :].take(active, axis=-1))
            K_aug = np.concatenate((K, K_f[..., None, :]), axis=-2)  # eq. (23)
            v_aug = np.concatenate((v, -f[..., None]), axis=-1)  # eq. (25)

        theta_new = None
        if len(active) == 0:
            u = np.zeros(q.shape[:-1] + (0,))
        elif prm.method == "fi":
            theta_new = integrate_theta(self._theta, K_aug, prm.gamma, dt, prm.law, prm.integrator)
            if prm.modified:
                u = control.modified_control(theta_new, K_aug, v_aug)  # eq. (21) / (24)
            else:
                u = control.plain_control(theta_new, v_aug)
        elif prm.method == "pinv":
            u = control.pinv_control(K_aug, v_aug)
        elif prm.method == "dls":
            # The damping schedule reads w of the task rows K, not of K_+ (7 x 6 for pose + obstacle on a
            # 6-DoF arm, whose w is always 0).
            u = control.dls_control(K_aug, v_aug, prm.dls_delta, prm.dls_w0, control.manipulability(K))
        else:
            u = control.transpose_control(K_aug, v_aug, prm.transpose_alpha)
        u_command = u
        if prm.joint_speed_limit is not None and len(active):
            peak = np.max(np.abs(u), axis=-1, keepdims=True)
            u = u * np.minimum(1.0, prm.joint_speed_limit / np.maximum(peak, 1e-300))
        if self._all_active:
            q_dot = u
        else:
            q_dot = np.zeros_like(q)
            q_dot[..., active] = u
        q_new = q + dt * q_dot
        # One reduction over everything new: a NaN or inf anywhere makes the sum non-finite.
        total = float(q_new.sum()) + (0.0 if theta_new is None else float(theta_new.sum()))
        if not math.isfinite(total) and not (
            np.all(np.isfinite(q_new)) and (theta_new is None or np.all(np.isfinite(theta_new)))
        ):
            raise NumericalError(
                f"the {prm.method} step at t = {self._t:.4f} s produced non-finite values; state left unchanged"
            )
        snap = Snapshot._make(
            t=self._t,
            q=q,
            q_dot=q_dot,
            u_command=u_command,
            position=p,
            rotation=R_ee,
            position_ref=ref.position,
            quat_ref=ref.quat,
            position_error=e_p,
            f=f,
            method=prm.method,
            K=K,
            theta=theta_new,
            K_aug=K_aug,
            quat_given=quat,
        )
        self._q = q_new
        if theta_new is not None:
            self._theta = theta_new
        self._t += dt
        return snap
