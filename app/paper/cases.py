"""The four case studies of the paper's section 6 as pure data: robot, gains, reference, duration.

Each case is built on ``fi_core`` and ``robots`` only (no viser, no matplotlib), so the headless
reproduction (:mod:`app.paper.reproduce`) and the browser app's presets run exactly the same setups.

Units. Cases I-III were tuned by the paper with lengths in centimetres (Gamma = I and 25 I, the DLS damping
delta = 300 cm^2 and threshold w0 = 10^3 cm^3); Case IV is the unitless planar arm (l = 2, 1, 1), which we
read as metres. :func:`build` returns a setup in the paper's units by default, or in any of ``UNITS``:
lengths scale by ``s`` (cm -> m: s = 0.01), Gamma by ``1/s^2``, delta by ``s^2`` and w0 by ``s^3`` (three
position rows), which leaves the closed loop unchanged for the position tasks (Cases I, II and IV without
the obstacle row). Rows that are not lengths do not scale: the orientation rows of Case III and the
obstacle row of Case IV then see a Gamma ``1/s^2`` times larger or smaller than in the paper's units, so
those two cases are exact only in their paper units (``CaseSetup.notes`` says so).

What the paper leaves open (the references, Lambda in Cases II and III, the planar arm's q(0), the
durations and the step) is chosen by the builders and recorded in each setup's ``notes``.

Layout: this module is the public API (:data:`CASES`, :func:`build`, :func:`build_run`, and the records
re-exported from :mod:`app.paper.case_setup`); :mod:`app.paper.zebra_cases` (Cases I-III, on the geometry of
:mod:`app.paper.zebra_geometry`) and :mod:`app.paper.planar_case` (Case IV) build the setups with the shared
steps of :mod:`app.paper.case_builder`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import fi_core as fc
from app.paper import planar_case, zebra_cases
from app.paper.case_builder import TITLES, UNITS
from app.paper.case_setup import CaseSetup, Reach, RunSpec
from fi_core.validation import check_choice

__all__ = ["CASES", "TRANSIENT", "UNITS", "CaseSetup", "CaseSpec", "Reach", "RunSpec", "build", "build_run"]

TRANSIENT = 1.0
"""Seconds excluded from the error statistics (Theta(0) = 0 and the initial orientation mismatch)."""


@dataclass(frozen=True)
class CaseSpec:
    """A case of section 6: its runs and the builder that makes a :class:`CaseSetup`."""

    name: str
    title: str
    robot: str
    paper_units: str
    """Units the paper's gains were given in."""
    runs: tuple[RunSpec, ...]
    """The runs the reproduction compares (the paper's figure for this case)."""
    claim: str
    """What the paper says this case shows."""
    builder: Callable[..., CaseSetup] = field(repr=False)


CASES: dict[str, CaseSpec] = {
    "case1": CaseSpec(
        "case1",
        TITLES["case1"],
        zebra_cases.ROBOT,
        zebra_cases.PAPER_UNITS,
        (RunSpec("FI", "fi"), RunSpec("DLS", "dls"), RunSpec("pinv", "pinv")),
        "FI tracks with small error through the singular neighbourhood with bounded joint speeds; pinv's "
        "joint speeds blow up; DLS trades error for speed.",
        zebra_cases.build_case1,
    ),
    "case2": CaseSpec(
        "case2",
        TITLES["case2"],
        zebra_cases.ROBOT,
        zebra_cases.PAPER_UNITS,
        (
            RunSpec("FI, Γ = I", "fi", (("gamma", 1.0),)),
            RunSpec("FI, Γ = 25 I", "fi", (("gamma", 25.0),)),
            RunSpec("DLS", "dls"),
            RunSpec("pinv", "pinv"),
        ),
        "FI stays bounded outside the workspace and recovers on re-entry; Gamma = 25 I deviates less at the "
        "transition points than Gamma = I.",
        zebra_cases.build_case2,
    ),
    "case3": CaseSpec(
        "case3",
        TITLES["case3"],
        zebra_cases.ROBOT,
        zebra_cases.PAPER_UNITS,
        tuple(
            RunSpec(f"λp = {lp:g}, λo = {lo:g}", "fi", (("lambda_p", lp), ("lambda_o", lo)))
            for lp, lo in ((100.0, 10.0), (10.0, 10.0), (10.0, 100.0))
        ),
        "The larger of lambda_p, lambda_o wins: position error smallest with (100, 10), orientation error "
        "smallest with (10, 100).",
        zebra_cases.build_case3,
    ),
    "case4": CaseSpec(
        "case4",
        TITLES["case4"],
        planar_case.ROBOT,
        planar_case.PAPER_UNITS,
        tuple(RunSpec(f"α_f = {a:g}", "fi", (("alpha_f", a),)) for a in (0.0, 0.5, 1.0, 2.0)),
        "The closest approach to the obstacle grows with alpha_f; alpha_f = 0 reproduces plain tracking.",
        planar_case.build_case4,
    ),
}


def build(name: str, units: str | None = None, method: str = "fi", **overrides: Any) -> CaseSetup:
    """Build one case with one method.

    Args:
        name: "case1" .. "case4".
        units: "cm" or "m"; default the paper's units ("cm" for Cases I-III, "m" for Case IV).
        method: One of ``fi_core.METHODS``.
        **overrides: ``SimulationParams`` fields (gamma, lambda_p, lambda_o, dls_delta, dls_w0, law, ...) given
            **in the paper's units** and converted like the defaults, plus ``duration`` (s), ``dt`` (s) and,
            for Case IV, ``alpha_f``.

    Raises:
        fi_core.InvalidParameterError: unknown case, units, method or override (the message lists the
            valid ones).
    """
    if name not in CASES:
        raise fc.InvalidParameterError("case", name, "one of " + ", ".join(CASES))
    spec = CASES[name]
    units = spec.paper_units if units is None else _check_units(units)
    check_choice("method", method, fc.METHODS)
    return spec.builder(units, method, overrides)


def build_run(name: str, run: RunSpec, units: str | None = None, **overrides: Any) -> CaseSetup:
    """The setup of one of ``CASES[name].runs`` (``overrides`` on top, e.g. a shorter duration)."""
    return build(name, units, run.method, **{**dict(run.overrides), **overrides})


def _check_units(units: str) -> str:
    if units not in UNITS:
        raise fc.InvalidParameterError("units", units, "one of " + ", ".join(repr(u) for u in UNITS))
    return units
