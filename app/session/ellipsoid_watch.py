"""Per-method ellipsoids: what each arm's method lets through, at most 10 times a second, in SI units.

While the ellipsoids are on, :class:`EllipsoidWatch` reads every displayed arm's latest step (main and
ghosts) on the runner's thread and computes, from the matrix its method inverted (K₊, over the active
joints) and its Θ:

* the kinematic ellipsoid of the task rows shown (``linear``: the position rows; ``angular``: the
  orientation rows of the pose task): ``{K u : ‖u‖ ≤ 1}`` (velocity) or its dual, (K Kᵀ)⁻¹'s (force);
* the method's own ellipsoid: the image of the unit ball of commands v by its achieved map
  ``A = K M`` (:mod:`fi_core.achieved_map`), or the dual of A (force), on the same rows;
* the readout: σ_min, κ and w of the task Jacobian K, the method's smallest and largest produced speed
  per unit command (the semi-axes of A's ellipsoid) and its joint-speed gain ``σ_max(M)`` (rad/s per m/s:
  what pinv pays for its sphere near a singularity).

Everything is finite: an infinite force semi-axis (a singular direction) is capped at ``FORCE_CAP``, an
arm whose numbers are not finite is left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import fi_core as fc
from app.session.arms import method_label
from app.session.filter_watch import step_in_si
from app.session.watch_gate import Watch
from fi_core.achieved_map import method_inverse
from fi_core.ellipsoid import KINDS, compute_conditioning, compute_ellipsoid
from fi_core.validation import check_choice

PERIOD = 0.1
"""Seconds of the runner's clock between two computations (10 Hz at most)."""
PARTS = ("linear", "angular")
FORCE_CAP = 1e3
"""Largest force semi-axis kept (the force ellipsoid is infinite along a singular direction)."""


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class ArmEllipsoid:
    """One arm's ellipsoids and readout, SI."""

    method: str
    label: str
    """Method label, e.g. "FI composite (eq. 18)"."""
    center: np.ndarray
    """(3,) the controlled point, m (world)."""
    kinematic_axes: np.ndarray
    """(3, 3) rotation: columns are the kinematic ellipsoid's axes (world)."""
    kinematic_semi: np.ndarray
    """(3,) its semi-axes: σ_i (m/rad or rad/rad) for velocity, 1/σ_i capped for force (0 off the task rows)."""
    method_axes: np.ndarray
    """(3, 3) rotation of the method's ellipsoid (world)."""
    method_semi: np.ndarray
    """(3,) its semi-axes: produced speed per unit command (velocity), or their inverses (force)."""
    sigma_min: float
    """Smallest singular value of the task Jacobian K (m/rad on position rows)."""
    kappa: float
    """σ_max/σ_min of K (inf at a singularity)."""
    w: float
    """sqrt(det(K Kᵀ)) (m³ for the spatial position task)."""
    produced: tuple[float, float]
    """(smallest, largest) produced speed per unit command along the rows shown (A's velocity semi-axes)."""
    joint_gain: float
    """σ_max(M): the largest joint speed per unit command, rad/s per m/s (rad/s per rad/s on angular rows)."""


@dataclass(frozen=True, eq=False)
class EllipsoidFrame:
    """Every displayed arm's ellipsoids at one instant."""

    t: float
    """The main arm's time at the step read, s."""
    kind: str
    """"velocity" or "force"."""
    part: str
    """"linear" or "angular" (the rows shown)."""
    note: str | None
    """Why the part asked for is not shown (the angular part of the position task), or None."""
    arms: dict[str, ArmEllipsoid]
    """Arm name ("main", "fi", "dls", "pinv") -> its ellipsoids."""


def _rows(params: fc.SimulationParams, part: str) -> tuple[list[int], tuple[int, ...]]:
    """(rows of K for the part, the world axes they are along)."""
    if params.task == "pose":
        return ([0, 1, 2], (0, 1, 2)) if part == "linear" else ([3, 4, 5], (0, 1, 2))
    axes = tuple(params.position_axes)
    return list(range(len(axes))), axes


def _ellipsoid_3d(block: np.ndarray, axes: tuple[int, ...], kind: str) -> tuple[np.ndarray, np.ndarray]:
    """(3, 3) rotation and (3,) semi-axes of a block's ellipsoid whose k rows lie along world ``axes``.

    The axes off the task rows (the normal of a planar task) get a zero semi-axis, for either kind: they
    are not part of the task, so neither a velocity nor a force is defined along them.
    """
    e = compute_ellipsoid(block, kind, cap=FORCE_CAP)
    k = len(axes)
    R = np.zeros((3, 3))
    R[list(axes), :k] = e.axes
    others = [a for a in (0, 1, 2) if a not in axes]
    for col, axis in enumerate(others, start=k):
        R[axis, col] = 1.0
    if np.linalg.det(R) < 0:
        R[:, 2] *= -1.0
    return R, np.concatenate((e.semi_axes, np.zeros(3 - k)))


def arm_ellipsoid(snapshot: fc.Snapshot, params: fc.SimulationParams, units, kind: str, part: str) -> ArmEllipsoid:
    """One arm's :class:`ArmEllipsoid` from its step (session units) and its parameters.

    Raises:
        fi_core.FiError: nothing to analyse (every joint locked) or a non-finite step.
    """
    step, prm = step_in_si(snapshot, params, units)
    K, K_aug = np.asarray(step.K, dtype=float), np.asarray(step.K_aug, dtype=float)
    m = K.shape[-2]
    if K.shape[-1] == 0:
        raise fc.InvalidParameterError("ellipsoids", "every joint locked", "at least one unlocked joint")
    M = method_inverse(
        prm.method, K_aug, step.theta, modified=prm.modified, dls_delta=float(prm.dls_delta),
        dls_w0=float(prm.dls_w0), transpose_alpha=prm.transpose_alpha, task_rows=m,
    )[:, :m]  # fmt: skip  # the task's commands; the objective rows' command is not the user's
    A = K @ M  # eq. (21) etc.: what the method produces, task rows only
    rows, axes = _rows(prm, part)
    kinematic_axes, kinematic_semi = _ellipsoid_3d(K[rows], axes, kind)
    achieved_block = A[np.ix_(rows, rows)]
    method_axes, method_semi = _ellipsoid_3d(achieved_block, axes, kind)
    speeds = np.linalg.svd(achieved_block, compute_uv=False)
    c = compute_conditioning(K)
    return ArmEllipsoid(
        method=prm.method,
        label=method_label(prm),
        center=units.to_si(np.asarray(snapshot.position, dtype=float)),
        kinematic_axes=kinematic_axes,
        kinematic_semi=kinematic_semi,
        method_axes=method_axes,
        method_semi=method_semi,
        sigma_min=float(c.sigma_min),
        kappa=float(c.kappa),
        w=float(c.w),
        produced=(float(speeds[-1]), float(speeds[0])),
        joint_gain=float(np.linalg.norm(M[:, rows], 2)),
    )


def _finite(e: ArmEllipsoid) -> bool:
    arrays = (e.center, e.kinematic_axes, e.kinematic_semi, e.method_axes, e.method_semi)
    scalars = (e.sigma_min, e.w, *e.produced, e.joint_gain)
    return all(np.all(np.isfinite(a)) for a in arrays) and all(math.isfinite(x) for x in scalars)


class EllipsoidWatch(Watch):
    """Whether the per-method ellipsoids are on, which kind and part, and the latest :class:`EllipsoidFrame`
    (``frame``); computed every ``period`` s of the runner's clock at most."""

    frame: EllipsoidFrame | None

    def __init__(self, period: float = PERIOD) -> None:
        super().__init__(period)
        self.kind = "velocity"
        self.part = "linear"

    @property
    def view(self) -> tuple[bool, str, str]:
        """(on, kind, part) in force."""
        return self.open, self.kind, self.part

    def set(self, open_: bool | None = None, kind: str | None = None, part: str | None = None) -> None:
        """Turn on or off, choose velocity/force and linear/angular (None: unchanged); validated first.

        Raises:
            InvalidParameterError: not a flag, an unknown kind or part.
        """
        if open_ is not None and not isinstance(open_, (bool, np.bool_)):
            raise fc.InvalidParameterError("ellipsoids", open_, "True or False")
        if kind is not None:
            check_choice("ellipsoid kind", kind, KINDS)
        if part is not None:
            check_choice("ellipsoid part", part, PARTS)
        self.kind = kind or self.kind
        self.part = part or self.part
        self.set_open(self.open if open_ is None else open_)  # and computes anew with the new kind or part

    def update(self, session, now: float) -> None:
        """Compute every displayed arm's ellipsoids if on, a period has passed and there is a new step.

        Args:
            session: The :class:`app.session.session.Session` (read on the runner's thread).
            now: The runner's clock, s.
        """
        snapshots = getattr(session, "last_snapshots", {})
        main = snapshots.get("main")
        if not self.open or not self.gate.due(main, now):
            return
        self.gate.passed(main, now)
        params = session.arms.main.params
        part = self.part
        note = None
        if part == "angular" and params.task != "pose":
            part, note = "linear", "the position task has no angular rows: showing the linear part"
        arms = {}
        for name in session.arms.running:
            snap = snapshots.get(name)
            if snap is None:
                continue
            try:
                e = arm_ellipsoid(snap, session.arms.sims[name].params, session.units, self.kind, part)
            except fc.FiError as exc:  # e.g. every joint locked: say so, keep running
                session.notice = f"ellipsoids: {exc}"
                continue
            if _finite(e):
                arms[name] = e
        self.frame = EllipsoidFrame(float(main.t), self.kind, part, note, arms)
        self.computed += 1
