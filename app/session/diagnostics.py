"""What the plots, the status line and the CSV show about one step, from its ``fi_core.Snapshot``, in SI.

The displayed arms run with a joint speed limit (so that pinv cannot fling the arm away), which hides how
fast each law *asks* the joints to move: ``Snapshot.u_command`` is u before that limit, so the plots can
show pinv's speed exploding honestly.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

import fi_core as fc
from app.session.units import METRES, Units, length_rows, w_unit


class Diagnostics(NamedTuple):
    """Scalars describing one step of one arm, SI units (m, rad, s)."""

    error_position: float
    """||e_p||, m."""
    error_orientation: float
    """||e_o|| (sine of half the angle error)."""
    manipulability: float
    """w = sqrt(det(K K^T)) of the task rows K (m^3 for a 3-D position or pose task, m^2 in a plane)."""
    sigma_min: float
    """Smallest singular value of K (0 when K has fewer columns than rows); in a centimetre session,
    that of the centimetre Jacobian times 0.01 (exact for the position rows)."""
    speed_commanded: float
    """||u|| before the joint speed limit, rad/s."""
    speed_applied: float
    """||q_dot|| actually applied, rad/s."""
    residual: float
    """||K_+ Theta - I||_F for FI, else 0."""
    f: float
    """Obstacle objective (0 without obstacle)."""


def compute(snap: fc.Snapshot, params: fc.SimulationParams, units: Units = METRES) -> Diagnostics:
    """All :class:`Diagnostics` of one step, converted to SI; non-finite values (none expected) become +inf.

    Args:
        snap: The step.
        params: The parameters it ran with (in ``units``).
        units: The session's length unit.
    """
    residual = snap.residual
    s = units.s
    values = Diagnostics(
        float(snap.position_error_norm) * s,
        float(snap.orientation_error_norm),
        float(snap.manipulability) * s ** length_rows(params),
        float(snap.sigma_min) * s,
        float(np.linalg.norm(snap.u_command)),
        float(snap.joint_speed),
        0.0 if residual is None else float(residual),
        float(snap.f),
    )
    return Diagnostics(*(v if np.isfinite(v) else np.inf for v in values))


def near_singular_message(diag: Diagnostics, params_si: fc.SimulationParams) -> str | None:
    """A warning when the task Jacobian is in the singular neighbourhood ``w < w0`` (the DLS threshold).

    The threshold is the same ``dls_w0`` that switches DLS damping on, so the warning says exactly when
    DLS starts to damp; FI needs no threshold at all.

    Args:
        diag: SI diagnostics of the main arm.
        params_si: Its parameters in SI.
    """
    if diag.manipulability < params_si.dls_w0:
        unit = w_unit(params_si)
        return (
            f"near singular: manipulability w = {diag.manipulability:.2e} {unit} < w0 = {params_si.dls_w0:.1e} "
            f"{unit} (sigma_min = {diag.sigma_min:.2e})"
        )
    return None
