"""What each method inverts, singular direction by singular direction: the math of the "filter view".

The derivation behind every number
----------------------------------
Take the full SVD ``K = U Σ Vᵀ`` (U (m, m) and V (n, n) orthogonal, σ_1 ≥ … ≥ σ_k, k = min(m, n), and
σ_i = 0 for k < i ≤ m) and write the estimate in those bases, ``X = Vᵀ Θ U`` (n, m). For K constant and
Γ = γ I, with ``KᵀK = V ΣᵀΣ Vᵀ`` and ``KKᵀ = U ΣΣᵀ Uᵀ``:

* right law, eq. (14): ``Θ̇ = −γ (KᵀKΘ − Kᵀ)``  ⇒  ``ẋ_ij = −γ (σ_i² x_ij − σ_i δ_ij)``;
* left law, eq. (16):  ``Θ̇ = −γ (ΘKKᵀ − Kᵀ)``  ⇒  ``ẋ_ij = −γ (σ_j² x_ij − σ_i δ_ij)``;
* composite, eq. (18): the sum of both        ⇒  ``ẋ_ij = −γ ((σ_i² + σ_j²) x_ij − 2 σ_i δ_ij)``.

(σ_i with i > k, or an index beyond a side's size, counts as 0.) Every component of X decouples: it
relaxes with the rate ``r_ij`` = γσ_i² (right), γσ_j² (left) or γ(σ_i² + σ_j²) (composite) towards
1/σ_i on the diagonal and 0 elsewhere; a component with r_ij = 0 keeps its value (property P1). The
diagonal term of direction i, the one that inverts it, thus has the time constant

    τ_i = 1 / (γ σ_i²)  (right and left laws),        τ_i = 1 / (2 γ σ_i²)  (composite law),

the matrix form of the scalar filter of eq. (7), τ = 1/(βk²). :func:`mode_rates` returns every r_ij.

Fractions inverted along u_i (1: as pinv does, 0: filtered out):

* plain law ``u = Θ v``: ``ρ_i = u_iᵀ K Θ u_i = σ_i x_ii``; as x_ii relaxes alone,
  ``1 − ρ_i(t) = (1 − ρ_i(0)) e^{−t/τ_i}`` exactly; ρ_i can be negative (the sign flip of section 3);
* modified law ``u = ΘΘᵀKᵀ v`` (eq. 21): v reaches K u through ``KΘΘᵀKᵀ = N Nᵀ`` (N = KΘ, eq. 22), so
  ``ρ_i^M = u_iᵀ N Nᵀ u_i = ‖Θᵀ Kᵀ u_i‖² = σ_i² Σ_j x_ij² ≥ 0``; once the off-diagonal x_ij have decayed
  ``ρ_i^M = ρ_i²``: from Θ(0) = 0 it starts quadratically and converges to 1 with the same τ_i;
* DLS (eq. of Nakamura & Hanafusa): ``K Kᵀ(KKᵀ + λ²I)⁻¹ = U diag(σ²/(σ² + λ²)) Uᵀ``, gain σ/(σ² + λ²);
* pinv: 1 where σ_i > rcond σ_1 (0 below: ``np.linalg.pinv`` drops it), with the gain 1/σ_i that explodes.

Which matrix: K₊, not K
-----------------------
With secondary objectives the FI estimates the inverse of ``K₊ = [K; K_f]`` (eqs. 23-24): the update law,
hence every τ_i and ρ_i above, lives in the SVD of K₊, and Θ₊ (n, m_e) only pairs with K₊. Analysing K
alone with the first m columns of Θ₊ would mix the coupling to the objective rows into the "fractions".
So the view analyses the matrix that was inverted (``Snapshot.K_aug``) and reports, per direction, its
``task_share`` ``‖u_i[:m]‖²``: an inactive obstacle (K_f ≈ 0, eq. 36's point) adds a direction along the
objective row with σ ≈ 0 and task share 0, which the weakest-direction reading skips. The same holds
for the baselines: the simulation applies pinv and DLS to K₊ too.

Matrix Γ
--------
For an SPD Γ the equations read ``Ẋ = −G (ΣᵀΣX + XΣΣᵀ − 2Σᵀ)`` with ``G = VᵀΓV``. They decouple only when
G is diagonal (Γ commutes with KᵀK; always for Γ = γI); then γ becomes ``g_i = G_ii = v_iᵀ Γ v_i`` in
every formula above. For any other Γ this module uses that same g_i (the gain along the joint direction
v_i), a first-order approximation that ignores the coupling through G's off-diagonal terms.

Every function accepts leading batch axes: K (..., m, n), Θ (..., n, m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fi_core import control
from fi_core.exceptions import InvalidParameterError, ShapeError
from fi_core.filtered_inverse import GAMMA_MAX, LAWS
from fi_core.validation import check_array, check_choice, check_gain, check_scalar

WELL_INVERTED = 0.9
"""Fraction from which a direction reads "inverted like pinv"."""
FILTERED_OUT = 0.1
"""Fraction below which a direction reads "not inverted"."""


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class FilterAnalysis:
    """Per singular direction of the inverted matrix K₊ (m_e rows), what each method does with it.

    Directions are indexed i = 0 … m_e − 1, largest σ first; directions beyond min(m_e, n) have σ = 0.
    FI fields are None when no Θ was given (a baseline method is running).
    """

    sigma: np.ndarray
    """(..., m_e) singular values σ_i, largest first, zero-padded to m_e (m/rad on position rows)."""
    directions: np.ndarray
    """(..., m_e, m_e) U: column i is the task-space direction u_i (sign as returned by the SVD)."""
    task_share: np.ndarray
    """(..., m_e) ``‖u_i[:m]‖²``: how much of u_i lies in the task rows (1 without objective rows)."""
    fi_time_constant: np.ndarray
    """(..., m_e) τ_i of the direction's diagonal term for the chosen law, s (inf where σ_i = 0)."""
    fi_fraction_plain: np.ndarray | None
    """(..., m_e) ``ρ_i = u_iᵀ K Θ u_i``, the fraction inverted by ``u = Θ v`` (can be < 0)."""
    fi_fraction_modified: np.ndarray | None
    """(..., m_e) ``u_iᵀ K Θ Θᵀ Kᵀ u_i``, the fraction inverted by ``u = ΘΘᵀKᵀv`` (eq. 21), ≥ 0."""
    fi_fraction: np.ndarray | None
    """(..., m_e) the fraction for the law in use (``modified`` chooses which of the two above)."""
    fi_gain: np.ndarray | None
    """(..., m_e) joint speed per unit command along u_i with the law in use, ``‖u(u_i)‖`` (rad/m)."""
    dls_damping: np.ndarray
    """(...) DLS damping λ² at this K (units of K squared), as :func:`fi_core.dls_control` uses it."""
    dls_fraction: np.ndarray
    """(..., m_e) σ_i² / (σ_i² + λ²) (0 where σ_i = 0)."""
    dls_gain: np.ndarray
    """(..., m_e) σ_i / (σ_i² + λ²) (0 where σ_i = 0)."""
    pinv_fraction: np.ndarray
    """(..., m_e) 1 where pinv inverts the direction (σ_i > rcond σ_1), else 0."""
    pinv_gain: np.ndarray
    """(..., m_e) 1/σ_i where pinv inverts the direction, else 0 (rad/m on position rows)."""
    weakest: np.ndarray
    """(...) int index of the weakest direction: smallest σ among those with task share ≥ 1/2."""
    arrow_direction: np.ndarray
    """(..., 3) unit world vector along the linear part of the weakest u_i (zeros if it has none)."""
    arrow_length: np.ndarray
    """(...) ``arrow_scale · σ_weakest``, m (the displacement of a 1 rad move along v_i, for scale 1)."""
    text: str | np.ndarray
    """One-line plain-language reading of the weakest direction (a (...) object array for a batch)."""


def dls_damping_of(K: np.ndarray, delta: float, w0: float) -> np.ndarray:
    """The DLS damping λ² that :func:`fi_core.dls_control` applies to K (Nakamura & Hanafusa).

    ``λ² = δ (1 − w/w0)²`` below the manipulability ``w = sqrt(det(K Kᵀ)) < w0``, else 0.

    Args:
        K: (..., m, n) Jacobian.
        delta: Maximum damping λ² (units of K squared).
        w0: Manipulability threshold (units of K to the power m).

    Returns:
        (...) λ².
    """
    return control.dls_damping(control.manipulability(K), delta, w0)


def mode_rates(sigma_rows: np.ndarray, sigma_cols: np.ndarray, gamma: float, law: str) -> np.ndarray:
    """Rates r_ij (1/s) at which each component x_ij of ``X = Vᵀ Θ U`` relaxes (module docstring).

    Args:
        sigma_rows: (..., n) σ_i along the joint-space directions v_i, zero-padded to n.
        sigma_cols: (..., m) σ_j along the task-space directions u_j, zero-padded to m.
        gamma: Scalar update gain γ > 0, 1/(s · units of K squared).
        law: "composite", "right" or "left".

    Returns:
        (..., n, m) rates; the diagonal ones are 1/τ_i.

    Raises:
        InvalidParameterError: unknown law.
    """
    check_choice("law", law, LAWS)
    a = np.square(sigma_rows)[..., :, None]
    b = np.square(sigma_cols)[..., None, :]
    if law == "right":
        return gamma * np.broadcast_to(a, np.broadcast_shapes(a.shape, b.shape))
    if law == "left":
        return gamma * np.broadcast_to(b, np.broadcast_shapes(a.shape, b.shape))
    return gamma * (a + b)


def _gain_along(gamma: float | np.ndarray, Vh: np.ndarray, m: int) -> np.ndarray:
    """(..., m) the update gain along each direction: γ, or ``v_iᵀ Γ v_i`` for a matrix (module docstring)."""
    k = min(m, Vh.shape[-1])
    if np.ndim(gamma) == 0:
        return np.full(Vh.shape[:-2] + (m,), float(gamma))
    g = np.zeros(Vh.shape[:-2] + (m,))
    g[..., :k] = np.einsum("...ij,jk,...ik->...i", Vh[..., :k, :], gamma, Vh[..., :k, :])
    return g


def _time_constants(sigma: np.ndarray, g: np.ndarray, law: str) -> np.ndarray:
    rate = (2.0 if law == "composite" else 1.0) * g * np.square(sigma)  # the diagonal r_ii
    with np.errstate(divide="ignore"):
        return np.where(rate > 0.0, 1.0 / np.where(rate > 0.0, rate, 1.0), np.inf)


def _fi_fractions(K: np.ndarray, theta: np.ndarray, U: np.ndarray, modified: bool):
    """Plain and modified fractions and the gain of the law in use, all (..., m)."""
    KU = K.swapaxes(-1, -2) @ U  # (..., n, m): column i is Kᵀ u_i = σ_i v_i
    thetaU = theta @ U  # (..., n, m): column i is Θ u_i
    plain = np.sum(KU * thetaU, axis=-2)  # u_iᵀ K Θ u_i = (Kᵀu_i)ᵀ (Θ u_i)
    W = theta.swapaxes(-1, -2) @ KU  # (..., m, m): column i is Θᵀ Kᵀ u_i
    mod = np.sum(W * W, axis=-2)  # ‖Θᵀ Kᵀ u_i‖² (eq. 21's N Nᵀ)
    if modified:
        gain = np.linalg.norm(theta @ W, axis=-2)  # ‖Θ Θᵀ Kᵀ u_i‖
    else:
        gain = np.linalg.norm(thetaU, axis=-2)  # ‖Θ u_i‖
    return plain, mod, gain


def _check_inputs(K, theta, gamma, law, modified, task_rows, position_axes):
    K = check_array("K", K)
    if K.ndim < 2 or K.shape[-1] < 1 or K.shape[-2] < 1:
        raise ShapeError("K", K.shape, "(..., m, n) with m, n >= 1 (at least one active joint)")
    m, n = K.shape[-2:]
    if theta is not None:
        theta = check_array("theta", theta)
        if theta.ndim < 2 or theta.shape[-2:] != (n, m):
            raise ShapeError("theta", theta.shape, f"(..., {n}, {m}) to pair with K of shape {K.shape}")
        try:
            batch = np.broadcast_shapes(K.shape[:-2], theta.shape[:-2])
        except ValueError:
            raise ShapeError("theta", theta.shape, f"batch axes that broadcast with K's {K.shape[:-2]}") from None
        K, theta = np.broadcast_to(K, batch + (m, n)), np.broadcast_to(theta, batch + (n, m))
    gamma = check_gain("gamma", gamma, n, high=GAMMA_MAX)
    check_choice("law", law, LAWS)
    if not isinstance(modified, (bool, np.bool_)):
        raise InvalidParameterError("modified", modified, "True or False")
    task_rows = m if task_rows is None else task_rows
    if isinstance(task_rows, bool) or not isinstance(task_rows, (int, np.integer)) or not 1 <= task_rows <= m:
        raise InvalidParameterError("task_rows", task_rows, f"an integer in [1, {m}] (the rows of K that are the task)")
    if position_axes is None:
        position_axes = (0, 1, 2)[: min(3, task_rows)]
    try:
        axes = tuple(position_axes)
    except TypeError:
        axes = (None,)
    bad = any(isinstance(a, bool) or not isinstance(a, (int, np.integer)) or a not in (0, 1, 2) for a in axes)
    if bad or len(set(axes)) != len(axes) or len(axes) > task_rows:
        raise InvalidParameterError(
            "position_axes", position_axes, f"at most {min(3, int(task_rows))} distinct world axes among 0, 1, 2"
        )
    return K, theta, gamma, int(task_rows), tuple(int(a) for a in axes)


def compute_filter_analysis(
    K: np.ndarray,
    theta: np.ndarray | None = None,
    *,
    gamma: float | np.ndarray = 1.0,
    law: str = "composite",
    modified: bool = True,
    dls_delta: float = 0.0,
    dls_w0: float = 0.0,
    task_rows: int | None = None,
    position_axes: tuple[int, ...] | None = None,
    arrow_scale: float = 1.0,
    rcond: float = 1e-15,
) -> FilterAnalysis:
    """Analyse what the FI, DLS and pinv invert along each singular direction of K (module docstring);
    returns a :class:`FilterAnalysis`.

    Args:
        K: (..., m_e, n) the matrix the solver inverts: K₊ = [K; K_f; …] with objective rows last, over the
            active joints (``Snapshot.K_aug``).
        theta: (..., n, m_e) the FI estimate Θ₊ (``Snapshot.theta``), or None for the baselines only.
        gamma: FI update gain: scalar γ or (n, n) SPD Γ (matrix: see "Matrix Γ"), 1/(s · units of K²).
        law: FI update law, "composite" (eq. 18), "right" (eq. 14) or "left" (eq. 16).
        modified: True for the control law ``u = ΘΘᵀKᵀv`` (eq. 21), False for ``u = Θ v``.
        dls_delta: DLS maximum damping λ² (units of K squared), as in :func:`fi_core.dls_control`.
        dls_w0: DLS manipulability threshold (units of K to the power m_e).
        task_rows: How many leading rows of K are the task (default all); the rest are objective rows.
        position_axes: World axes of the leading linear-velocity rows of K (``(0, 1, 2)`` for the
            position and pose tasks, e.g. ``(0, 1)`` for a planar xy task); they give the arrow. Default:
            the first ``min(3, task_rows)`` of x, y, z.
        arrow_scale: Arrow length per unit of σ_min, m per (m/rad), > 0.
        rcond: Relative cut-off below which pinv drops a direction (as :func:`fi_core.pinv_control`).

    Raises:
        ShapeError: K not (..., m, n) with m, n ≥ 1, or theta not (..., n, m) with compatible batch axes.
        InvalidParameterError: NaN/inf inputs, bad gain, law, flag, rows, axes, scale or cut-off.
    """
    K, theta, gamma, task_rows, axes = _check_inputs(K, theta, gamma, law, modified, task_rows, position_axes)
    dls_delta = check_scalar("dls_delta", dls_delta, low=0.0)
    dls_w0 = check_scalar("dls_w0", dls_w0, low=0.0)
    arrow_scale = check_scalar("arrow_scale", arrow_scale, low=0.0, low_inclusive=False)
    rcond = check_scalar("rcond", rcond, low=0.0, high=1.0, low_inclusive=False, high_inclusive=False)
    m = K.shape[-2]
    U, s, Vh = np.linalg.svd(K, full_matrices=True)
    sigma = np.zeros(K.shape[:-2] + (m,))
    sigma[..., : s.shape[-1]] = s
    # The damping schedule reads the task rows' manipulability, as Simulation's DLS does (an objective row
    # would make det(K_+ K_+^T) ~ 0 and keep DLS fully damped).
    lam2 = dls_damping_of(K[..., :task_rows, :], dls_delta, dls_w0)
    dls_fraction, dls_gain, pinv_fraction, pinv_gain = _baselines(sigma, lam2, rcond)
    tau = _time_constants(sigma, _gain_along(gamma, Vh, m), law)
    plain = mod = fi_fraction = fi_gain = None
    if theta is not None:
        plain, mod, fi_gain = _fi_fractions(K, theta, U, modified)
        fi_fraction = mod if modified else plain
    task_share = np.sum(np.square(U[..., :task_rows, :]), axis=-2)
    weakest = _weakest(sigma, task_share)
    u_weak = np.take_along_axis(U, weakest[..., None, None], axis=-1)[..., 0]  # (..., m)
    arrow = _arrow(u_weak, axes)
    sigma_weak = np.take_along_axis(sigma, weakest[..., None], axis=-1)[..., 0]
    analysis = dict(
        sigma=sigma,
        directions=U,
        task_share=task_share,
        fi_time_constant=tau,
        fi_fraction_plain=plain,
        fi_fraction_modified=mod,
        fi_fraction=fi_fraction,
        fi_gain=fi_gain,
        dls_damping=lam2,
        dls_fraction=dls_fraction,
        dls_gain=dls_gain,
        pinv_fraction=pinv_fraction,
        pinv_gain=pinv_gain,
        weakest=weakest,
        arrow_direction=arrow,
        arrow_length=arrow_scale * sigma_weak * (np.linalg.norm(arrow, axis=-1) > 0),
    )
    unit = "m/rad" if task_rows == len(axes) and axes else ""  # pose rows mix m/rad and rad/rad
    return FilterAnalysis(**analysis, text=_texts(analysis, unit))


def _baselines(sigma: np.ndarray, lam2: np.ndarray, rcond: float) -> tuple[np.ndarray, ...]:
    """DLS fraction and gain, pinv fraction and gain, all (..., m); 0 wherever a method drops a direction."""
    denom = np.square(sigma) + lam2[..., None]
    safe = np.where(denom > 0, denom, 1.0)
    dls_fraction = np.where(sigma > 0, np.square(sigma) / safe, 0.0)
    dls_gain = np.where(sigma > 0, sigma / safe, 0.0)
    kept = sigma > rcond * sigma[..., :1]  # np.linalg.pinv's cut-off, relative to sigma_1
    pinv_gain = np.where(kept, 1.0 / np.where(kept, sigma, 1.0), 0.0)
    return dls_fraction, dls_gain, kept.astype(float), pinv_gain


def _weakest(sigma: np.ndarray, task_share: np.ndarray) -> np.ndarray:
    # Directions that are mostly objective rows (an inactive obstacle's σ ≈ 0) are not what the arm
    # "cannot do"; if every direction is such (cannot happen with task_rows >= 1/2 of m), take them all.
    eligible = task_share >= 0.5
    eligible = np.where(np.any(eligible, axis=-1, keepdims=True), eligible, True)
    return np.argmin(np.where(eligible, sigma, np.inf), axis=-1)


def _arrow(u: np.ndarray, axes: tuple[int, ...]) -> np.ndarray:
    """(..., 3) unit world vector from the linear rows of u (..., m); zeros if they are ~0."""
    arrow = np.zeros(u.shape[:-1] + (3,))
    for row, axis in enumerate(axes):
        arrow[..., axis] = u[..., row]
    norm = np.linalg.norm(arrow, axis=-1, keepdims=True)
    # The SVD's sign is arbitrary: point the largest component positive so the arrow does not flicker.
    idx = np.argmax(np.abs(arrow), axis=-1)[..., None]
    sign = np.where(np.take_along_axis(arrow, idx, axis=-1) < 0, -1.0, 1.0)
    ok = norm > 1e-9
    return np.where(ok, sign * arrow / np.where(ok, norm, 1.0), 0.0)


def format_duration(seconds: float) -> str:
    """A time constant for people: "11 s", "2 ms", "40 µs", "∞" (never inverted)."""
    if not math.isfinite(seconds):
        return "∞"
    if seconds >= 1.0:
        return f"{seconds:.3g} s"
    if seconds >= 1e-3:
        return f"{seconds * 1e3:.3g} ms"
    return f"{seconds * 1e6:.3g} µs"


def describe_direction(
    sigma: float, tau: float, fraction: float | None, pinv_gain: float, dls_fraction: float, unit: str = "m/rad"
) -> str:
    """One line reading a direction's numbers, e.g. "weakest direction: σ = 0.003 m/rad, τ = 11 s: …".

    Args:
        sigma: σ of the direction. tau: the FI's τ, s. fraction: the FI's fraction (None: no FI running).
        pinv_gain: 1/σ (0 if pinv drops it). dls_fraction: DLS's fraction. unit: σ's unit, "" for mixed rows.
    """
    head = f"weakest direction: σ = {sigma:.3g}{' ' + unit if unit else ''}"
    if sigma <= 0.0:
        return head + ": singular, no method can move along it (pinv drops it; the FI keeps Θ's part, P1)"
    if fraction is None:
        return head + f": pinv gain 1/σ = {pinv_gain:.3g}, DLS inverts {100 * dls_fraction:.0f} %"
    head += f", τ = {format_duration(tau)}: "
    if fraction >= WELL_INVERTED:
        return head + f"inverted like pinv (ρ = {fraction:.2f}, gain 1/σ = {pinv_gain:.3g})"
    if fraction < -FILTERED_OUT:
        return head + f"the plain law drives it backwards (ρ = {fraction:.2f}; the modified law, eq. 21, never does)"
    if fraction <= FILTERED_OUT:
        return head + f"the FI is not inverting it (ρ = {fraction:.2f}), the arm will not swing"
    return head + f"partly inverted (ρ = {fraction:.2f}), converging over ~τ"


def _texts(a: dict, unit: str) -> str | np.ndarray:
    w = a["weakest"]

    def pick(name):
        return None if a[name] is None else np.take_along_axis(a[name], w[..., None], axis=-1)[..., 0]

    sig, tau, frac, pg, dls = (
        pick(k) for k in ("sigma", "fi_time_constant", "fi_fraction", "pinv_gain", "dls_fraction")
    )
    out = np.empty(w.shape, dtype=object)
    for idx in np.ndindex(w.shape):
        out[idx] = describe_direction(
            float(sig[idx]),
            float(tau[idx]),
            None if frac is None else float(frac[idx]),
            float(pg[idx]),
            float(dls[idx]),
            unit,
        )
    return out[()] if w.ndim == 0 else out


def analyze_snapshot(snapshot, params, *, arrow_scale: float = 1.0) -> FilterAnalysis:
    """:func:`compute_filter_analysis` of a :class:`fi_core.Simulation` step, with its parameters.

    The arrow belongs at ``snapshot.position`` (the controlled point).

    Args:
        snapshot: A :class:`fi_core.Snapshot` (uses ``K``, ``K_aug`` and ``theta``).
        params: The :class:`fi_core.SimulationParams` that produced it.
        arrow_scale: See :func:`compute_filter_analysis`.
    """
    axes = params.position_axes if params.task == "position" else (0, 1, 2)
    return compute_filter_analysis(
        snapshot.K_aug,
        snapshot.theta,
        gamma=params.gamma,
        law=params.law,
        modified=params.modified,
        dls_delta=params.dls_delta,
        dls_w0=params.dls_w0,
        task_rows=snapshot.K.shape[-2],
        position_axes=axes,
        arrow_scale=arrow_scale,
    )
