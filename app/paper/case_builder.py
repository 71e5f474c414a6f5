"""What every case builder shares: units, overrides, gain conversion, and the assembly of a :class:`CaseSetup`.

A builder (:mod:`app.paper.zebra_cases`, :mod:`app.paper.planar_case`) starts from :func:`start_case` (the
robot's chain scaled to the setup's units, q0, the joint locks, the overrides split and the gains converted
from the paper's units) and ends with :func:`finish_case` (title, duration and step unless overridden, and
the notes on units).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

import fi_core as fc
import robots
from app.paper.case_setup import CaseSetup
from fi_core.validation import check_scalar

UNITS = ("cm", "m")
"""Length units a case can be built in."""

METRES_PER_UNIT = {"cm": 0.01, "m": 1.0}

TITLES = {
    "case1": "Case I - internal singularities",
    "case2": "Case II - boundary singularities",
    "case3": "Case III - position and orientation",
    "case4": "Case IV - obstacle avoidance",
}

_FIXED_FIELDS = {"method", "obstacle", "task", "position_axes", "joint_mask"}
"""SimulationParams fields a case defines and an override may not change."""

AXES = "xyz"


@dataclass(frozen=True)
class CaseStart:
    """A case being built: its robot in the setup's units, its gains converted, its overrides split."""

    name: str
    robot: str
    units: str
    """Length unit of the setup."""
    paper_units: str
    """Length unit the paper's gains were given in."""
    scale: float
    """Paper units -> setup units (cm -> m: 0.01)."""
    method: str
    chain: fc.Chain
    q0: np.ndarray
    """(n,) rad."""
    joint_mask: tuple[bool, ...] | None
    case_kw: dict[str, Any]
    """Case-level overrides (duration, dt and the case's own keys), validated."""
    gains: dict[str, Any]
    """SimulationParams fields (defaults and overrides) in the setup's units."""

    def params(self, **fixed: Any) -> fc.SimulationParams:
        """The run's parameters: the method, the locks, the gains and ``fixed`` (task, obstacle, ...)."""
        return fc.SimulationParams(method=self.method, joint_mask=self.joint_mask, **fixed, **self.gains)


def start_case(
    name: str,
    units: str,
    method: str,
    overrides: Mapping[str, Any],
    *,
    robot: str,
    paper_units: str,
    q0: np.ndarray,
    joint_mask: tuple[bool, ...] | None,
    defaults: Mapping[str, Any],
    position_rows: int,
    case_keys: tuple[str, ...] = (),
) -> CaseStart:
    """Load ``robot`` scaled to ``units``, split ``overrides`` and convert the gains.

    Args:
        defaults: SimulationParams fields in the paper's units.
        position_rows: Length rows of the task (3, or 2 for the planar arm): the unit of w0.
        case_keys: Case-level override keys besides duration and dt (e.g. "alpha_f").

    Raises:
        fi_core.InvalidParameterError: an unknown or fixed override, or a bad duration/dt.
    """
    case_kw, param_kw = _split_overrides(name, overrides, ("duration", "dt", *case_keys))
    scale = METRES_PER_UNIT[paper_units] / METRES_PER_UNIT[units]
    model = robots.shared(robot)  # read-only, shared with the live demo's robot (no second parse)
    to_units = 1.0 / METRES_PER_UNIT[units]
    chain = model.chain if to_units == 1.0 else model.chain.scaled(to_units)
    gains = _convert_params({**defaults, **param_kw}, scale, position_rows)
    return CaseStart(name, robot, units, paper_units, scale, method, chain, q0.copy(), joint_mask, case_kw, gains)


def finish_case(
    start: CaseStart,
    *,
    period: float,
    dt: float,
    unit_caveat: str = "",
    **fields: Any,
) -> CaseSetup:
    """The :class:`CaseSetup`: ``fields`` (params, reference, notes, ee_link, ...) plus what ``start`` knows.

    ``period`` and ``dt`` are the duration (one period of the reference) and the step unless overridden;
    the notes get a line on the units (``unit_caveat`` when not built in the paper's units).
    """
    fields.setdefault("obstacle", None)
    fields.setdefault("control_points", "ee")
    fields["notes"] = (*fields["notes"], _unit_note(start, unit_caveat))
    return CaseSetup(
        name=start.name,
        title=TITLES[start.name],
        robot=start.robot,
        chain=start.chain,
        q0=start.q0,
        joint_mask=start.joint_mask,
        units=start.units,
        duration=start.case_kw.get("duration", period),
        dt=start.case_kw.get("dt", dt),
        **fields,
    )


def _split_overrides(
    name: str, overrides: Mapping[str, Any], case_keys: tuple[str, ...]
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Case-level keys (duration, dt, ...) versus SimulationParams fields; raise on anything else."""
    fields = {f.name for f in dataclasses.fields(fc.SimulationParams)} - _FIXED_FIELDS
    case_kw, param_kw = {}, {}
    for key, value in overrides.items():
        if key in case_keys:
            case_kw[key] = value
        elif key in fields:
            param_kw[key] = value
        else:
            valid = ", ".join(sorted(fields | set(case_keys)))
            raise fc.InvalidParameterError(f"override for {name}", key, f"one of {valid}")
    for key in ("duration", "dt"):
        if key in case_kw:
            high = 1.0 if key == "dt" else 3600.0
            case_kw[key] = check_scalar(key, case_kw[key], low=0.0, high=high, low_inclusive=False)
    return case_kw, param_kw


def _convert_params(params: dict[str, Any], s: float, position_rows: int) -> dict[str, Any]:
    """Gains given in paper units -> the setup's units (lengths times ``s``)."""
    out = dict(params)
    if "gamma" in out:
        out["gamma"] = float(out["gamma"]) / s**2
    if "dls_delta" in out:
        out["dls_delta"] = float(out["dls_delta"]) * s**2
    if "dls_w0" in out:
        out["dls_w0"] = float(out["dls_w0"]) * s**position_rows
    return out


def _unit_note(start: CaseStart, caveat: str) -> str:
    paper = start.paper_units
    if start.units == paper:
        return f"Run in the paper's units ({paper}): the gains mean what they meant in the paper."
    return f"Built in {start.units} from the paper's {paper}: Gamma, delta and w0 are converted.{caveat}"


def length_text(value: float, units: str) -> str:
    """A length for the notes, with its value in cm when the setup is in another unit."""
    text = f"{value:.3g} {units}"
    if units != "cm":
        text += f" ({value * METRES_PER_UNIT[units] / METRES_PER_UNIT['cm']:.3g} cm)"
    return text


def dominant_plane(normal: np.ndarray) -> tuple[int, int]:
    """The world coordinate plane closest to the plane with this normal."""
    k = int(np.argmax(np.abs(normal)))
    return tuple(i for i in range(3) if i != k)  # type: ignore[return-value]
