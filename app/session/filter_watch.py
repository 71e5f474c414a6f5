"""The filter view's numbers: what each method inverts along each singular direction, at most 10 times a second.

While the filter view is open, :class:`FilterWatch` analyses the main arm's latest step
(``fi_core.filter_analysis.analyze_snapshot``: the SVD of the matrix the solver inverts, K₊ over the active
joints) on the runner's thread, no more often than ``PERIOD`` of the runner's clock, and hands the frame a
:class:`FilterFrame` in SI units. Closed, it computes nothing.

Everything a :class:`FilterFrame` holds is finite except the time constants (τ = ∞ along a direction with
σ = 0, which the panel prints as "∞"); the arrow is zero (hidden) whenever its numbers are not finite, so no
NaN can reach the scene.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import fi_core as fc
from app.session.units import Units, length_rows
from app.session.watch_gate import Watch
from fi_core.filter_analysis import FilterAnalysis, analyze_snapshot, describe_direction

PERIOD = 0.1
"""Seconds of the runner's clock between two analyses (10 Hz at most)."""
ARROW_SCALE = 1.0
"""Arrow length per unit of σ_min, m per (m/rad): the displacement of a 1 rad move along v_min."""
ARROW_BASE = 0.3
"""Length of the arrow at σ_min = 0, as a fraction of the reach: it sticks out of the target's gizmo (0.3 x
reach) so that the direction stays visible exactly where it matters, at the singularity."""


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class FilterFrame:
    """The filter view at one instant: per singular direction i of K₊ (largest σ first), SI units."""

    t: float
    """Simulation time of the analysed step (the main arm's own clock), s."""
    method: str
    """The main arm's method ("fi", "dls", "pinv", "transpose")."""
    sigma: np.ndarray
    """(m_e,) σ_i (m/rad on the position rows, 1/rad on orientation rows)."""
    task_share: np.ndarray
    """(m_e,) fraction of u_i in the task rows (< 1 for a direction mixed with the obstacle's row)."""
    fi_fraction: np.ndarray | None
    """(m_e,) ρ_i for the law in use (None when the main arm does not run the FI)."""
    dls_fraction: np.ndarray
    """(m_e,) σ_i² / (σ_i² + λ²) at the current DLS damping λ²."""
    dls_damping: float
    """λ², m² (0 outside DLS's singular neighbourhood)."""
    pinv_gain: np.ndarray
    """(m_e,) 1/σ_i (0 where pinv drops the direction), rad/m on position rows."""
    tau: np.ndarray
    """(m_e,) the FI's time constant τ_i of the law in use, s (inf where σ_i = 0)."""
    weakest: int
    """Index of the weakest task direction."""
    text: str
    """One-line plain-language reading of the weakest direction."""
    arrow_start: np.ndarray
    """(3,) where the arrow starts: the controlled point, m (world)."""
    arrow_vector: np.ndarray
    """(3,) the arrow: along the linear part of the weakest u_i, length ARROW_BASE·reach + ARROW_SCALE·σ_min, m;
    zeros when that direction has no linear part (then it is hidden)."""


def analyze_in_si(snapshot: fc.Snapshot, params: fc.SimulationParams, units: Units) -> FilterAnalysis:
    """The analysis of one step, with K₊ and Θ₊ converted from the session's length unit to metres
    (:func:`step_in_si`)."""
    if units.s == 1.0:
        return analyze_snapshot(snapshot, params, arrow_scale=1.0)
    step, params_si = step_in_si(snapshot, params, units)
    return analyze_snapshot(step, params_si, arrow_scale=1.0)


def step_in_si(
    snapshot: fc.Snapshot, params: fc.SimulationParams, units: Units
) -> tuple[StepInSi, fc.SimulationParams]:
    """K, K₊ and Θ₊ of a step, and its parameters, from the session's length unit to metres.

    The length rows of K₊ (m per rad) scale by ``units.s``; Θ₊'s matching columns by 1/s; the gains by
    ``units.params_to_si``. The orientation and objective rows are unitless and do not change.
    """
    if units.s == 1.0:
        return StepInSi(K=snapshot.K, K_aug=snapshot.K_aug, theta=snapshot.theta), params
    rows = length_rows(params)
    scale = np.ones(snapshot.K_aug.shape[-2])
    scale[:rows] = units.s
    theta = None if snapshot.theta is None else snapshot.theta / scale
    K_aug = snapshot.K_aug * scale[:, None]
    K = snapshot.K * scale[: snapshot.K.shape[-2], None]
    return StepInSi(K=K, K_aug=K_aug, theta=theta), units.params_to_si(params)


@dataclass(frozen=True)
class StepInSi:
    """The three fields of a snapshot that the analysis reads."""

    K: np.ndarray
    K_aug: np.ndarray
    theta: np.ndarray | None


def _finite(a: np.ndarray | None) -> np.ndarray | None:
    return None if a is None else np.where(np.isfinite(a), a, 0.0)


def to_frame(analysis: FilterAnalysis, t: float, method: str, start: np.ndarray, reach: float) -> FilterFrame:
    """A :class:`FilterFrame` from an analysis (SI), the controlled point ``start`` (m) and the reach (m)."""
    fi = method == "fi"
    sigma = np.asarray(analysis.sigma, dtype=float)
    length = ARROW_BASE * reach + ARROW_SCALE * float(sigma[int(analysis.weakest)])
    direction = np.asarray(analysis.arrow_direction, dtype=float)
    vector = direction * length
    start = np.asarray(start, dtype=float)
    if not (np.all(np.isfinite(vector)) and np.all(np.isfinite(start)) and np.linalg.norm(direction) > 0.5):
        vector = np.zeros(3)
    damping = float(analysis.dls_damping)
    return FilterFrame(
        t=float(t),
        method=method,
        sigma=_finite(sigma),
        task_share=_finite(analysis.task_share),
        fi_fraction=_finite(analysis.fi_fraction) if fi else None,
        dls_fraction=_finite(analysis.dls_fraction),
        dls_damping=damping if math.isfinite(damping) else 0.0,
        pinv_gain=_finite(analysis.pinv_gain),
        tau=np.where(np.isnan(analysis.fi_time_constant), np.inf, analysis.fi_time_constant),
        weakest=int(analysis.weakest),
        text=str(analysis.text) if fi else _baseline_text(analysis),
        arrow_start=np.where(np.isfinite(start), start, 0.0),
        arrow_vector=vector,
    )


def _baseline_text(analysis: FilterAnalysis) -> str:
    """The reading of the weakest direction when the main arm does not run the FI (no ρ to read)."""
    i = int(analysis.weakest)
    return describe_direction(
        float(analysis.sigma[i]), math.inf, None, float(analysis.pinv_gain[i]), float(analysis.dls_fraction[i]), ""
    )


class FilterWatch(Watch):
    """Whether the filter view is open, and its latest :class:`FilterFrame` (``frame``, None while closed);
    analysed every ``period`` s of the runner's clock at most."""

    frame: FilterFrame | None

    def __init__(self, period: float = PERIOD) -> None:
        super().__init__(period)

    def update(self, session, now: float) -> None:
        """Analyse the main arm's latest step if the view is open, a period has passed and there is a new step.

        Args:
            session: The :class:`app.session.session.Session` (read on the runner's thread).
            now: The runner's clock, s.
        """
        snapshot = getattr(session, "last_main_snapshot", None)
        if not self.open or not self.gate.due(snapshot, now):
            return
        main = session.arms.main
        units = session.units
        try:
            analysis = analyze_in_si(snapshot, main.params, units)
        except fc.FiError as exc:  # e.g. every joint locked: nothing to analyse; say so, keep running
            self.frame = None
            session.notice = f"filter view: {exc}"
            self.gate.passed(snapshot, now)
            return
        start = units.to_si(np.asarray(snapshot.position, dtype=float))
        self.frame = to_frame(analysis, snapshot.t, main.params.method, start, session.geometry.reach * units.s)
        self.gate.passed(snapshot, now)
        self.computed += 1
