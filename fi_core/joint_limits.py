"""Joint limits as one more augmented objective (eqs. 23-25), and a plain velocity clamp for any method.

The objective
-------------
For each active joint with position q, limits [lower, upper] and activation distance ``margin`` (d),

    s_up = max(0, q − (upper − d)) / d,    s_lo = max(0, (lower + d) − q) / d,
    f_l(q) = α Σ_joints (s_up² + s_lo²),   K_l = ∂f_l/∂q = (2α/d) (s_up − s_lo)   (one row, eq. 23),

and the row's command is ``v_l = −f_l`` (eq. 25): the FI (or any method on K₊) then asks ``ḟ_l = −f_l``,
i.e. pushes every joint in its activation band back towards the band's inner edge.

Why this shape (and not the obstacle's Gaussian of eq. 36):

* it is exactly 0, with ``K_l = 0``, farther than d from every limit: the paper folds the gain into f
  (eq. 36, the remark after eq. 25) so that an inactive objective leaves a zero row; here the row is exactly
  zero, so a robot well inside its limits moves exactly as without the objective;
* it keeps growing past the limit. A Gaussian bump centred at a limit peaks there and its gradient turns
  round beyond it, so a joint that overshoots would be pushed further out;
* it is C¹ (K_l is continuous, zero at the band's edge), so K₊ changes continuously and the FI's estimate
  Θ₊ can follow it; and K_l stays bounded (2α/d at the limit, growing linearly past it). A log barrier,
  infinite at the limit, would make K₊ — and the FI's stiffness γσ_max² — unbounded.

It is a soft constraint, like the obstacle: when the task and the limits conflict (more rows than joints)
the augmented least squares trades them, with α setting the priority (f in the units of α, the rate 1/s
of ``v_l = −f_l`` folded into α as the paper does for λ_f). :func:`clamp_velocity` is the hard guarantee,
for every method, and can be applied after the objective.

In the closed loop: ``SimulationParams(joint_limits=JointLimits.from_chain(chain))`` appends the row after
the task rows and the obstacle row for every method (Θ gets one more column), and
``joint_limit_clamp=True`` applies :func:`clamp_velocity` (mode "clip", with dt) after the joint speed limit;
``Snapshot.f_limits`` and ``Snapshot.limit_margin`` report f_l and the smallest distance to a limit.

Continuous joints have infinite limits and contribute nothing; locked joints (not in ``active``) neither:
they cannot move, so a term of theirs would only add an unreachable command to v₊.
Everything accepts leading batch axes of q (..., n).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fi_core.exceptions import InvalidParameterError, ShapeError
from fi_core.validation import check_array, check_choice, check_scalar

GAIN_MAX = 1e6
"""Largest objective gain α accepted (units of f)."""
CLAMP_MODES = ("clip", "scale")


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class JointLimits:
    """Position limits of n joints and the parameters of the limit objective (module docstring).

    Raises:
        ShapeError: lower, upper, margin of different or non-vector shapes.
        InvalidParameterError: NaN limits, lower ≥ upper, a margin ≤ 0 or over half a finite range, a gain
            outside [0, 1e6], names of the wrong length.
    """

    lower: np.ndarray
    """(n,) lower limits, rad (revolute) or m (prismatic); ``-inf`` where there is none."""
    upper: np.ndarray
    """(n,) upper limits, same units; ``inf`` where there is none."""
    margin: float | np.ndarray = 0.1
    """Activation distance d (scalar or (n,)), same units, > 0: f_l is 0 farther than d from a limit."""
    gain: float = 1.0
    """Gain α ≥ 0 of the objective (0 disables it), units of f_l."""
    names: tuple[str, ...] | None = field(default=None)
    """Optional joint names, for error messages."""

    def __post_init__(self) -> None:
        lower, upper = (self._limit_vector(k) for k in ("lower", "upper"))
        if lower.shape != upper.shape:
            raise ShapeError("upper", upper.shape, f"{lower.shape} like lower")
        n = lower.shape[0]
        names = tuple(f"joint {i}" for i in range(n)) if self.names is None else tuple(self.names)
        if len(names) != n:
            raise InvalidParameterError("names", self.names, f"{n} joint names")
        for i in range(n):
            if not lower[i] < upper[i]:
                raise InvalidParameterError(
                    f"limits of {names[i]}", (float(lower[i]), float(upper[i])), "lower < upper (inf for none)"
                )
        margin = check_array("margin", self.margin)
        if margin.ndim > 1 or (margin.ndim == 1 and margin.shape != (n,)):
            raise ShapeError("margin", margin.shape, f"() or ({n},)")
        margin = np.broadcast_to(margin, (n,)).copy()
        half = (upper - lower) / 2.0  # inf for a one-sided or unlimited joint
        for i in range(n):
            if not 0.0 < margin[i] <= half[i]:
                raise InvalidParameterError(
                    f"margin of {names[i]}", float(margin[i]), f"a distance in (0, {half[i]:g}] (half its range)"
                )
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        object.__setattr__(self, "margin", margin)
        object.__setattr__(self, "gain", check_scalar("joint limit gain", self.gain, low=0.0, high=GAIN_MAX))
        object.__setattr__(self, "names", names)

    def _limit_vector(self, name: str) -> np.ndarray:
        try:
            arr = np.array(getattr(self, name), dtype=float)
        except (TypeError, ValueError):
            raise InvalidParameterError(name, getattr(self, name), "a vector of numbers (inf for none)") from None
        if arr.ndim != 1 or arr.shape[0] < 1:
            raise ShapeError(name, arr.shape, "(n,) with n >= 1")
        if np.any(np.isnan(arr)):
            raise InvalidParameterError(name, getattr(self, name), "numbers or ±inf (no NaN)")
        return arr

    @classmethod
    def from_chain(cls, chain, margin: float | np.ndarray = 0.1, gain: float = 1.0) -> JointLimits:
        """The limits of a :class:`fi_core.Chain`'s actuated joints (from its URDF), with their names."""
        return cls(chain.lower, chain.upper, margin, gain, chain.actuated_joint_names)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.lower.shape[0]

    def check_q(self, q: np.ndarray) -> np.ndarray:
        """q as a finite float array of trailing size n (a copy)."""
        return check_array("q", q, (self.n,))


def _active_index(limits: JointLimits, active: np.ndarray | None) -> np.ndarray:
    if active is None:
        return np.arange(limits.n)
    idx = np.asarray(active)
    if idx.dtype == bool:
        if idx.shape != (limits.n,):
            raise ShapeError("active", idx.shape, f"({limits.n},) booleans or joint indices")
        return np.flatnonzero(idx)
    if idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer) or np.any((idx < 0) | (idx >= limits.n)):
        raise InvalidParameterError("active", active, f"indices in [0, {limits.n - 1}] or {limits.n} booleans")
    return idx


def objective(limits: JointLimits, q: np.ndarray, active: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The limit objective f_l and its gradient row K_l over the active joints (module docstring).

    Args:
        limits: The limits.
        q: (..., n) joint positions, rad or m.
        active: Indices (or an (n,) boolean mask) of the controlled joints; default all.

    Returns:
        ``(f_l, K_l)``: (...) objective (units of α) and (..., n_active) its gradient, per rad or m.

    Raises:
        ShapeError, InvalidParameterError: q not (..., n) and finite, or bad ``active``.
    """
    idx = _active_index(limits, active)
    return objective_unchecked(limits, limits.check_q(q), idx)


def objective_unchecked(limits: JointLimits, q: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`objective` without validation, for the hot loop: q (..., n) finite, idx (n_active,) int indices."""
    q = q[..., idx]
    d = limits.margin[idx]
    s_up = np.maximum(0.0, q - (limits.upper[idx] - d)) / d  # 0 for upper = inf (q - inf = -inf)
    s_lo = np.maximum(0.0, (limits.lower[idx] + d) - q) / d
    f = limits.gain * np.sum(s_up**2 + s_lo**2, axis=-1)
    K_l = (2.0 * limits.gain / d) * (s_up - s_lo)
    return f, K_l


def augment(
    limits: JointLimits, q: np.ndarray, K: np.ndarray, v: np.ndarray, active: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Append the limit row: ``K₊ = [K; K_l]`` (eq. 23) and ``v₊ = [v; −f_l]`` (eq. 25).

    Args:
        limits: The limits.
        q: (..., n) joint positions.
        K: (..., m, n_active) the Jacobian so far (task rows, then e.g. the obstacle row).
        v: (..., m) its command.
        active: As in :func:`objective`.

    Returns:
        (..., m + 1, n_active) and (..., m + 1).
    """
    f, K_l = objective(limits, q, active)
    K = np.asarray(K, dtype=float)
    if K.shape[-1] != K_l.shape[-1]:
        raise ShapeError("K", K.shape, f"(..., m, {K_l.shape[-1]}): one column per active joint")
    batch = np.broadcast_shapes(K.shape[:-2], f.shape)
    K_l = np.broadcast_to(K_l[..., None, :], batch + (1, K.shape[-1]))
    K_plus = np.concatenate((np.broadcast_to(K, batch + K.shape[-2:]), K_l), axis=-2)  # eq. (23)
    v = np.broadcast_to(np.asarray(v, dtype=float), batch + (K.shape[-2],))
    v_plus = np.concatenate((v, np.broadcast_to(-f, batch)[..., None]), axis=-1)  # eq. (25)
    return K_plus, v_plus


def clamp_velocity(
    limits: JointLimits,
    q: np.ndarray,
    u: np.ndarray,
    dt: float | None = None,
    active: np.ndarray | None = None,
    mode: str = "clip",
) -> np.ndarray:
    """Remove the part of a joint velocity that would push a joint past its limit (any method).

    Without ``dt``: a joint at or beyond a limit may not move further out. With ``dt``: ``q + dt u`` may not
    cross a limit either (a joint already beyond one may stay or come back, never go further).

    Args:
        limits: The limits.
        q: (..., n) joint positions.
        u: (..., n_active) joint velocities of the active joints, rad/s or m/s.
        dt: Step, s (> 0), or None.
        active: As in :func:`objective`.
        mode: "clip" clamps each offending component alone (the others are untouched: the direction of u
            changes); "scale" scales the whole u down uniformly (the direction is kept, but one joint at
            its limit stops every joint).

    Returns:
        (..., n_active) the clamped velocity (a new array).
    """
    check_choice("clamp mode", mode, CLAMP_MODES)
    idx = _active_index(limits, active)
    q = limits.check_q(q)
    u = check_array("u", u, (len(idx),))
    if dt is not None:
        dt = check_scalar("dt", dt, low=0.0, low_inclusive=False)
    return clamp_velocity_unchecked(limits, q, u, dt, idx, mode)


def clamp_velocity_unchecked(
    limits: JointLimits, q: np.ndarray, u: np.ndarray, dt: float | None, idx: np.ndarray, mode: str = "clip"
) -> np.ndarray:
    """:func:`clamp_velocity` without validation, for the hot loop (q (..., n), u (..., len(idx)) finite)."""
    q = q[..., idx]
    lower, upper = limits.lower[idx], limits.upper[idx]
    if dt is None:
        hi = np.where(q >= upper, 0.0, np.inf)
        lo = np.where(q <= lower, 0.0, -np.inf)
    else:
        hi = np.maximum(0.0, (upper - q) / dt)  # inf for upper = inf
        lo = np.minimum(0.0, (lower - q) / dt)
    if mode == "clip":
        return np.clip(u, lo, hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(u > hi, hi / u, np.where(u < lo, lo / u, 1.0))
    return u * np.min(ratio, axis=-1, initial=1.0)[..., None]


def limit_distance(limits: JointLimits, q: np.ndarray) -> np.ndarray:
    """(..., n) signed distance of each joint to its nearest limit (negative past it; inf if unlimited)."""
    q = limits.check_q(q)
    return np.minimum(q - limits.lower, limits.upper - q)
