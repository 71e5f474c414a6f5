"""The closed loop of section 5: kinematic control ``q_dot = u`` (eq. 29) driven by one of the laws.

One :meth:`Simulation.step` does, at time t with state (q, Theta):

1. forward kinematics and the geometric Jacobian at the end-effector point (:class:`PointKinematics`);
2. the task: K (position rows, optionally a subset of axes, or the full pose) and
   ``v = r_dot + Lambda e`` (eqs. 11, 35), assembled by :func:`fi_core.task.compute_task`;
3. with an obstacle, the augmentation ``K_+ = [K; K_f]``, ``v_+ = [v; -f]`` (eqs. 23-25); with joint
   limits (``params.joint_limits``), one more row ``K_l``, ``-f_l`` after it (``fi_core.joint_limits``);
4. the method: FI (Theta advanced over dt with K frozen, then ``u = Theta Theta^T K^T v``, eq. 21, using the
   updated Theta), pinv, DLS (its damping schedule reads the manipulability of the task rows K, never of
   K_+) or the transpose; this u, before the joint speed limit, is ``Snapshot.u_command``;
5. the joint speed limit (uniform scaling), then, with ``params.joint_limit_clamp``, the clamp that keeps
   ``q + dt u`` within the joint limits (it only shrinks components, so the speed limit still holds);
6. ``q <- q + dt u`` on the unlocked joints.

The returned :class:`Snapshot` describes the instant t (q(t), u(t), errors at t); the state then holds t + dt.
If anything non-finite would be produced the step raises :class:`NumericalError` and the state is unchanged.

A batch: ``q0`` of shape (B, n) simulates B robots at once (every robot shares the scalar parameters, and
the gains given as (B,) arrays in :class:`SimulationParams` are per robot). The reference is shared, or one
per robot: a reference whose samples are (B, 3) and (B, 4), such as :class:`fi_core.reference.StaticPoses`
(B dragged targets). Element i then equals a single-robot simulation from ``q0[i]`` with ``params.robot(i)``
and its own target to ~1e-11 per step (a scalar-gain batch shares one squaring count, so its exact step
rounds differently). More leading axes (..., n) are accepted with scalar gains.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from fi_core import control, quaternion
from fi_core import joint_limits as limits_mod
from fi_core import obstacle as obstacle_mod
from fi_core import task as task_mod
from fi_core.chain import Chain
from fi_core.control_points import CONTROL_POINT_MODES, ControlPoints, _point3, make_control_points
from fi_core.exceptions import InvalidParameterError, NumericalError, ShapeError
from fi_core.filtered_inverse import integrate_scalar_single, integrate_theta
from fi_core.params import LAMBDA_MAX, METHODS, SimulationParams
from fi_core.point_kinematics import PointKinematics
from fi_core.reference import Reference, StaticPose, StaticPoses
from fi_core.snapshot import Snapshot
from fi_core.validation import check_scalar

__all__ = [
    "CONTROL_POINT_MODES",
    "LAMBDA_MAX",
    "METHODS",
    "ControlPoints",
    "Simulation",
    "SimulationParams",
    "Snapshot",
    "make_control_points",
]

_DEFAULT_PARAMS = SimulationParams()  # immutable: shared by every Simulation built without params


class Simulation:
    """Closed-loop kinematic control of a chain's end-effector point.

    Knows nothing of threads or GUIs: one owner calls :meth:`step` and the setters.

    Args:
        chain: The kinematic chain.
        params: Initial parameters (per-robot gains of shape (B,) need ``q0`` of shape (B, n)).
        reference: Target trajectory; default: a static pose at the end-effector's initial pose (the first
            robot's, for a batch).
        q0: (n,) initial configuration (default zeros), or (B, n) for a batch of B robots.
        ee_link: End-effector link (name or index; default the chain's last link).
        ee_point: (3,) controlled point in the end-effector link frame, m (default its origin).
        control_points: Where the obstacle objective is evaluated (default the end-effector point).

    Raises:
        InvalidParameterError: bad params for this chain (joint_mask length, gamma matrix size, per-robot
            gains whose length is not the batch size B, joint_limits not of the chain's n joints);
            ShapeError: q0 or ee_point of the wrong shape.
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
        self._params = _DEFAULT_PARAMS if params is None else params
        _check_params(chain, self._params, self._q0.shape)
        self._control_points = None  # None: the end-effector point, built on first use
        if control_points is not None:
            self.set_control_points(control_points)
        self._kinematics = _point_kinematics(chain, self.ee_index, self.ee_point)
        self.reset()
        self._reference = None  # None: the pose at q0, computed on first use
        if reference is not None:
            self.set_reference(reference)

    # ------------------------------------------------------------------ state
    @property
    def params(self) -> SimulationParams:
        return self._params

    @property
    def reference(self) -> Reference:
        if self._reference is None:
            self._reference = self._pose_at(self._q0)
        return self._reference

    @property
    def control_points(self) -> ControlPoints:
        """Where the obstacle objective is evaluated."""
        if self._control_points is None:
            self._control_points = ControlPoints((self.ee_index,), self.ee_point[None])
        return self._control_points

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
            q0 = self.chain.check_q(q0, "q0")
            _check_params(self.chain, self._params, q0.shape)
            self._q0 = q0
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
        """Replace the target trajectory (sampled from the current t on).

        Raises:
            InvalidParameterError: no ``sample(t)``, or samples of another shape than one target for every
                robot ((3,) and (4,)) or one each (batch shape + (3,), + (4,)).
        """
        _check_reference(reference, self._q.shape[:-1], self._t)
        self._reference = reference

    def set_control_points(self, control_points: ControlPoints) -> None:
        """Replace where the obstacle objective is evaluated."""
        if not isinstance(control_points, ControlPoints):
            raise InvalidParameterError("control_points", control_points, "a ControlPoints (see make_control_points)")
        for i in control_points.links:
            self.chain.link_index(i)
        self._control_points = control_points

    def set_params(self, params: SimulationParams) -> None:
        """Swap the parameters atomically; Theta is kept unless its shape changes (then it restarts at 0)."""
        _check_params(self.chain, params, self._q.shape)
        old = self._params
        self._params = params
        if self._theta_shape(params) != self._theta.shape or self._active_of(params).tolist() != self._active.tolist():
            self._reset_theta()
        elif params.method == "fi" and old.method != "fi":
            self._reset_theta()
        else:
            self._plan()

    def current_pose(self) -> StaticPose:
        """A static target at the end-effector's current pose (the first robot's, for a batch)."""
        return self._pose_at(self._q)

    def current_poses(self) -> StaticPoses:
        """One static target per robot of a batch, each at its own end-effector's current pose.

        Raises:
            InvalidParameterError: not a batch of shape (B, n).
        """
        if self._q.ndim != 2:
            raise InvalidParameterError("q", self._q.shape, "a batch (B, n) for one pose per robot")
        p, R, _, _ = self._kinematics(self._q)
        return StaticPoses(np.array(p, dtype=float), quaternion.from_matrix(np.asarray(R)))

    # ------------------------------------------------------------------ internals
    def _pose_at(self, q: np.ndarray) -> StaticPose:
        # The step's own arithmetic: a simulation started on this pose sees an error of exactly zero.
        p, R, _, _ = self._kinematics(q)
        return StaticPose(p.reshape(-1, 3)[0], quaternion.from_matrix(R.reshape(-1, 3, 3)[0]))

    def _active_of(self, params: SimulationParams) -> np.ndarray:
        if params.joint_mask is None:
            return _all_joints(self.chain.n_dof)
        return np.flatnonzero(np.array(params.joint_mask, dtype=bool))

    def _theta_shape(self, params: SimulationParams) -> tuple[int, ...]:
        m = params.augmented_dim  # task rows + obstacle row + joint-limit row
        return self._q.shape[:-1] + (len(self._active_of(params)), m)

    def _reset_theta(self) -> None:
        self._active = self._active_of(self._params)
        self._all_active = len(self._active) == self.chain.n_dof
        self._zero_f = np.zeros(self._q.shape[:-1])
        self._theta = np.zeros(self._theta_shape(self._params))
        self._plan()

    def _plan(self) -> None:
        # Everything the hot loop derives from the parameters alone, computed once per parameter change.
        prm = self._params

        def per_robot(value):  # (B,) -> (B, 1) so that it scales rows of (B, m) arrays
            return value[:, None] if isinstance(value, np.ndarray) and value.ndim == 1 else value

        lambda_p, lambda_o = per_robot(prm.lambda_p), per_robot(prm.lambda_o)
        self._gains = task_mod.gain_rows(prm.task, prm.position_axes, lambda_p, lambda_o)  # (m,) or (B, m)
        self._pose = prm.task == "pose"
        if self._gains.ndim == 2 and not self._pose:
            # Batch-last memory like the position task's e_p and K, so that v is too: the FI step and the
            # modified law then run element-last (exact_step._exact_last) without a copy.
            self._gains = np.ascontiguousarray(self._gains.T).T
        self._scalar_single = self._q.ndim == 1 and not isinstance(prm.gamma, np.ndarray)
        # One robot, every joint active, no secondary objective, the point moved by a joint: the task on floats.
        self._lean = (
            self._q.ndim == 1
            and self._all_active
            and prm.obstacle is None
            and prm.joint_limits is None
            and (self._pose or prm.position_axes == (0, 1, 2))
            and isinstance(self._kinematics, PointKinematics)
        )
        self._rows = 6 if self._pose else 3  # a position task never reads the angular rows of J
        self._gain_list = self._gains.tolist() if self._gains.ndim == 1 else None
        self._theta_ones = np.ones(self._theta.size)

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
        ref = (self.reference if self._reference is None else self._reference).sample(self._t)
        q, active = self._q, self._active
        f = f_limits = self._zero_f
        if self._lean:
            p, R_ee, K, e_p, quat, v = self._task_lean(q, ref)
            K_aug, v_aug = K, v
        else:
            p, R_ee, K, e_p, quat, v, state = self._task(q, ref)
            K_aug, v_aug = K, v
            if prm.obstacle is not None or prm.joint_limits is not None:
                cp = self.control_points if prm.obstacle is not None else None
                K_aug, v_aug, f, f_limits = _augment(prm, self.chain, cp, state, q, active, K, v, self._zero_f)
        u_command, theta_new = _control(prm, self._theta, K, K_aug, v_aug, dt, self._scalar_single)
        u = u_command
        if prm.joint_speed_limit is not None and len(active):
            u = _limit_speed(u, prm.joint_speed_limit)
        if prm.joint_limit_clamp:  # after the speed limit: it only shrinks components, so that still holds
            u = limits_mod.clamp_velocity_unchecked(prm.joint_limits, q, u, dt, active)
        if self._all_active:
            q_dot = u
        else:
            q_dot = np.zeros_like(q)
            q_dot[..., active] = u
        q_new = q + dt * q_dot
        if not _all_finite(q_new, theta_new, self._theta_ones):
            self._check_finite(q_new, theta_new)
        snap = Snapshot._make(
            {
                "t": self._t,
                "q": q,
                "q_dot": q_dot,
                "u_command": u_command,
                "position": p,
                "rotation": R_ee,
                "position_ref": ref.position,
                "quat_ref": ref.quat,
                "position_error": e_p,
                "f": f,
                "f_limits": f_limits,
                "joint_limits": prm.joint_limits,
                "theta": theta_new,
                "method": prm.method,
                "K": K,
                "K_aug": K_aug,
                "quat_given": quat,
            }
        )
        self._q = q_new
        if theta_new is not None:
            self._theta = theta_new
        self._t += dt
        return snap

    def _task(self, q: np.ndarray, ref) -> tuple:
        """(p, R_ee, K, e_p, phi or None, v, kinematic state) of the task at q (eqs. 11, 34, 35), any batch."""
        p, R_ee, J, state = self._kinematics(q, self._rows)  # J (..., 6, n), or (B, 3, n) for a position task
        if not self._all_active:
            J = J.take(self._active, axis=-1)  # (..., 6, n_active)
        e_p = ref.position - p
        quat = e_o = None
        if self._pose:
            # A batch: e_o straight from R_d R^T (no quaternion; the snapshot derives phi if asked).
            e_o = quaternion.orientation_error_batch(ref.quat, R_ee) if q.ndim == 2 else None
            if e_o is None:
                quat, e_o = quaternion.signed_error(ref.quat, R_ee)  # eq. (34)
        prm = self._params
        K, v = task_mod.compute_task(prm.task, prm.position_axes, J, e_p, e_o, ref.velocity, ref.omega, self._gains)
        return p, R_ee, K, e_p, quat, v, state

    def _task_lean(self, q: np.ndarray, ref) -> tuple:
        """:meth:`_task` of one robot with every joint active and all three position axes, on Python floats
        (fewer NumPy calls than the array path, with the same result); no kinematic state (nothing reads it)."""
        p, R_ee, J, _ = self._kinematics.single(q)  # J (6, n)
        (px, py, pz), (rx, ry, rz), (vx, vy, vz) = p.tolist(), ref.position.tolist(), ref.velocity.tolist()
        ex, ey, ez = rx - px, ry - py, rz - pz
        g = self._gain_list
        if self._pose:
            quat, (ox, oy, oz) = quaternion.signed_error_floats(ref.quat, R_ee)  # eq. (34)
            wx, wy, wz = ref.omega.tolist()
            v = (vx + g[0] * ex, vy + g[1] * ey, vz + g[2] * ez, wx + g[3] * ox, wy + g[4] * oy, wz + g[5] * oz)
            return p, R_ee, J, np.array((ex, ey, ez)), quat, np.array(v)  # eq. (35)
        v = (vx + g[0] * ex, vy + g[1] * ey, vz + g[2] * ez)  # eq. (11)
        return p, R_ee, J[:3], np.array((ex, ey, ez)), None, np.array(v)

    def _check_finite(self, q_new: np.ndarray, theta_new: np.ndarray | None) -> None:
        if not (np.all(np.isfinite(q_new)) and (theta_new is None or np.all(np.isfinite(theta_new)))):
            method = self._params.method
            raise NumericalError(
                f"the {method} step at t = {self._t:.4f} s produced non-finite values; state left unchanged"
            )


def _check_reference(reference: Reference, batch: tuple[int, ...], t: float) -> None:
    """Raise unless ``reference`` samples one target for every robot or one per robot of ``batch``."""
    if not hasattr(reference, "sample"):
        raise InvalidParameterError("reference", reference, "an object with sample(t)")
    sample = reference.sample(t)
    for name, k in (("position", 3), ("velocity", 3), ("quat", 4), ("omega", 3)):
        shape = np.shape(getattr(sample, name, None))  # no such field: () and the message below
        if shape not in ((k,), batch + (k,)):
            one_each = f" or one per robot {batch + (k,)}" if batch else " (one robot)"
            raise InvalidParameterError(
                f"reference {name}", shape, f"samples of shape ({k},){one_each}: {type(reference).__name__}"
            )


@functools.lru_cache(maxsize=64)
def _all_joints(n: int) -> np.ndarray:
    """(n,) read-only ``arange(n)``: the active joints without a joint mask, shared (built once per n)."""
    out = np.arange(n)
    out.setflags(write=False)
    return out


def _check_params(chain: Chain, params: SimulationParams, q_shape: tuple[int, ...]) -> None:
    """Raise if ``params`` do not fit the chain and the shape of q (see :class:`Simulation`'s Raises)."""
    if not isinstance(params, SimulationParams):
        raise InvalidParameterError("params", params, "a SimulationParams")
    if params.joint_mask is not None and len(params.joint_mask) != chain.n_dof:
        raise InvalidParameterError(
            "joint_mask",
            params.joint_mask,
            f"{chain.n_dof} booleans, one per joint of " + ", ".join(chain.actuated_joint_names),
        )
    n_active = _n_active(chain, params)
    if np.ndim(params.gamma) == 2 and np.shape(params.gamma)[0] != n_active:
        raise InvalidParameterError(
            "gamma", params.gamma, f"a scalar or a ({n_active}, {n_active}) matrix (one row per active joint)"
        )
    size = params.batch_size
    if size is not None and (len(q_shape) != 2 or q_shape[0] != size):
        name = params.per_robot_fields[0]
        expected = (
            f"a scalar or ({q_shape[0]},): one value per robot of the batch q of shape {q_shape}"
            if len(q_shape) == 2
            else f"a scalar: per-robot gains need a batch q of shape (B, {chain.n_dof}), here q is {q_shape}"
        )
        raise InvalidParameterError(name, getattr(params, name), expected)
    if params.joint_limits is not None and params.joint_limits.n != chain.n_dof:
        raise InvalidParameterError(
            "joint_limits",
            f"limits of {params.joint_limits.n} joints",
            f"limits of {chain.n_dof} joints, one per joint of " + ", ".join(chain.actuated_joint_names),
        )


def _n_active(chain: Chain, params: SimulationParams) -> int:
    return chain.n_dof if params.joint_mask is None else int(np.count_nonzero(params.joint_mask))


def _control(
    prm: SimulationParams,
    theta: np.ndarray,
    K: np.ndarray,
    K_aug: np.ndarray,
    v_aug: np.ndarray,
    dt: float,
    single: bool,
) -> tuple[np.ndarray, np.ndarray | None]:
    """(u, Theta after the step or None) of ``prm.method``, before the speed limit; ``single``: one robot and
    a scalar gamma (the FI's single-robot integrator)."""
    if K.shape[-1] == 0:
        return np.zeros(K.shape[:-2] + (0,)), None
    method = prm.method
    if method == "fi":
        integrate = integrate_scalar_single if single else integrate_theta
        theta_new = integrate(theta, K_aug, prm.gamma, dt, prm.law, prm.integrator)
        if prm.modified:
            return control.modified_control(theta_new, K_aug, v_aug), theta_new  # eq. (21) / (24)
        return control.plain_control(theta_new, v_aug), theta_new
    if method == "pinv":
        return control.pinv_control(K_aug, v_aug), None
    if method == "dls":
        # The damping schedule reads w of the task rows K, not of K_+ (7 x 6 for pose + obstacle on a
        # 6-DoF arm, whose w is always 0); without an obstacle K_+ is K and dls_control computes it.
        w = None if K_aug is K else control.manipulability(K)
        return control.dls_control(K_aug, v_aug, prm.dls_delta, prm.dls_w0, w), None
    return control.transpose_control(K_aug, v_aug, prm.transpose_alpha), None


def _limit_speed(u: np.ndarray, limit: float) -> np.ndarray:
    """u scaled uniformly (per robot) so that no joint exceeds ``limit``; Python floats for one robot."""
    if u.ndim == 1:
        return u * min(1.0, limit / max(float(np.max(np.abs(u))), 1e-300))
    peak = np.max(np.abs(u), axis=-1, keepdims=True)
    return u * np.minimum(1.0, limit / np.maximum(peak, 1e-300))


def _all_finite(q_new: np.ndarray, theta_new: np.ndarray | None, theta_ones: np.ndarray) -> bool:
    """Whether q and Theta after the step are finite, by one reduction each: a NaN or inf anywhere makes it
    non-finite (for one robot a product, whose overflow only costs the full check)."""
    if q_new.ndim == 1:
        return math.isfinite(q_new.dot(q_new)) and (
            theta_new is None or math.isfinite(theta_new.ravel().dot(theta_ones))
        )
    return math.isfinite(float(q_new.sum()) + (0.0 if theta_new is None else float(theta_new.sum())))


def _point_kinematics(chain: Chain, link: int, point: np.ndarray) -> PointKinematics | _GeneralKinematics:
    # Built once per (chain, link, point) and kept on the chain: constructing a Simulation for an existing
    # chain then costs no precomputation.
    cache = chain.__dict__.setdefault("_point_kinematics_cache", {})
    key = (link, point.tobytes())
    found = cache.get(key)
    if found is None:
        if chain._owner[link] == 0:  # no actuated joint moves the point: the general path
            found = _GeneralKinematics(chain, link, point)
        else:
            found = PointKinematics(chain, link, point)
        cache[key] = found
    return found


class _GeneralKinematics:
    """:meth:`Chain.forward` + :meth:`Chain.point_kinematics` behind :class:`PointKinematics`'s interface."""

    def __init__(self, chain: Chain, link: int, point: np.ndarray) -> None:
        self.chain, self.link, self.point = chain, link, point

    def __call__(self, q: np.ndarray, rows: int = 6):
        state = self.chain.forward(q)
        p, R, J_lin, J_ang = self.chain.point_kinematics(state, self.link, self.point)
        return p, R, np.concatenate((J_lin, J_ang), axis=-2), state


def _augment(prm, chain, cp, state, q, active, K, v, zero_f):
    """K₊ and v₊ with the secondary objectives' rows after the task rows (eqs. 23, 25): the obstacle's
    (eqs. 36-37), then the joint limits' (``fi_core.joint_limits``); also f and f_limits ((...) each)."""
    f = f_limits = zero_f
    K_aug, v_aug = K, v
    if prm.obstacle is not None:
        pc, Jc = chain.point_jacobians(state, cp.links, cp.points)
        f, K_f = obstacle_mod.objective(prm.obstacle, pc, Jc[..., :3, :].take(active, axis=-1))
        K_aug = np.concatenate((K_aug, K_f[..., None, :]), axis=-2)  # eq. (23)
        v_aug = np.concatenate((v_aug, -f[..., None]), axis=-1)  # eq. (25)
    if prm.joint_limits is not None:
        f_limits, K_l = limits_mod.objective_unchecked(prm.joint_limits, q, active)
        K_aug = np.concatenate((K_aug, K_l[..., None, :]), axis=-2)  # eq. (23)
        v_aug = np.concatenate((v_aug, -f_limits[..., None]), axis=-1)  # eq. (25)
    return K_aug, v_aug, f, f_limits
