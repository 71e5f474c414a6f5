"""Case IV on the planar 3R arm (l = 2, 1, 1): obstacle avoidance through the augmented Jacobian.

The paper's arm and obstacle are unitless; we read them as metres.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

import fi_core as fc
from app.paper.case_builder import finish_case, start_case
from app.paper.case_setup import CaseSetup
from fi_core.validation import check_scalar

PAPER_UNITS = "m"
ROBOT = "planar_3r"

# Obstacle of section 6.4 (unitless in the paper; metres here).
_MU = np.array([2.0, 0.75, 0.0])
_Q0_PLANAR = np.array([-np.pi / 6, np.pi / 3, np.pi / 3])  # rad; the paper gives none
_DLS_PLANAR = {"dls_delta": 0.1, "dls_w0": 0.5}  # m^2, m^2 (2 rows): not in the paper, for the app's DLS


def build_case4(units: str, method: str, overrides: Mapping[str, Any]) -> CaseSetup:
    """Case IV: a straight line through the obstacle's centre mu, with the obstacle row weighted by alpha_f."""
    start = start_case(
        "case4",
        units,
        method,
        overrides,
        robot=ROBOT,
        paper_units=PAPER_UNITS,
        q0=_Q0_PLANAR,
        joint_mask=None,
        defaults={"gamma": 5.0, "lambda_p": 5.0, **_DLS_PLANAR},
        position_rows=2,
        case_keys=("alpha_f",),
    )
    s, chain = start.scale, start.chain
    alpha = check_scalar("alpha_f", start.case_kw.get("alpha_f", 1.0), low=0.0)
    obstacle = fc.Obstacle(center=_MU * s, radii=np.full(3, 0.2 * s), rotation=np.eye(3), alpha=alpha)
    ee_link = chain.link_names[-1]
    p0 = chain.link_transform(start.q0, ee_link)[:3, 3]
    # A straight line through mu, back and forth, starting at the end-effector.
    direction = (_MU * s - p0) / np.linalg.norm(_MU * s - p0)
    end = _MU * s + direction * 0.8 * s
    period = 12.0
    notes = (
        "Reference: a straight line through mu = (2, 0.75) and back (cosine profile, period 12 s), starting "
        "at the end-effector; the paper does not give its path or q(0) (we use q(0) = [-pi/6, pi/3, pi/3]).",
        "Obstacle: mu = (2, 0.75), R_f = I, D_f = 0.2^2 I at the end-effector; Gamma = 5 I, Lambda = 5 I "
        "(paper). With the obstacle row Theta is 3 x 3 (the paper writes 0_{3x2}, the size without it).",
        "alpha_f = 0 keeps the obstacle row at zero, which by property P1 leaves Theta's extra column at 0: "
        "plain tracking.",
    )
    return finish_case(
        start,
        period=period,
        dt=2e-3,
        unit_caveat=" Exact without the obstacle row only: the objective f is unitless.",
        params=start.params(position_axes=(0, 1), obstacle=obstacle),
        obstacle=obstacle,
        reference=fc.Line(p0, end, period),
        notes=notes,
        ee_link=ee_link,
        ee_point=np.zeros(3),
        plane=(0, 1),
        reach=None,
        task_note="line through the obstacle",
    )
