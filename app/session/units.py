"""The length unit the session simulates in, and the conversions between it and the SI units shown.

The demo runs in metres, except the paper's Case III, which runs on the Zebra Zero scaled to centimetres
(the paper's units): there the balance between the position rows (lengths) and the orientation rows
(unitless) is the paper's, so the case shows the trade-off the paper describes (``docs/reproduction.md``).
Whatever the unit inside, everything the view shows and every command it sends is SI: a :class:`Units`
converts lengths and gains at the session's boundary.

Gains scale with the unit ``s`` (metres per unit): Gamma in 1/(s unit^2) is ``Gamma_SI s^2``, the DLS
damping delta (unit^2) is ``delta_SI / s^2``, the threshold w0 (unit^r for r length rows) is
``w0_SI / s^r``; Lambda (1/s) and the joint speed limit (rad/s) do not scale.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

import fi_core as fc

METRES_PER_UNIT = {"m": 1.0, "cm": 0.01}
"""The units a session can run in."""


def length_rows(params: fc.SimulationParams) -> int:
    """Rows of the task Jacobian that are lengths: 3 for a spatial position or pose task, 2 in a plane."""
    return 3 if params.task == "pose" else len(params.position_axes)


def w_unit(params: fc.SimulationParams) -> str:
    """The unit of the manipulability w = sqrt(det(K K^T)) of the task rows: "m³", "m²" or "m"."""
    return {1: "m", 2: "m²", 3: "m³"}[length_rows(params)]


@dataclass(frozen=True)
class Units:
    """A session's length unit: ``name`` ("m" or "cm") and ``s``, metres per unit."""

    name: str = "m"

    def __post_init__(self) -> None:
        if self.name not in METRES_PER_UNIT:
            raise fc.InvalidParameterError("units", self.name, "one of " + ", ".join(map(repr, METRES_PER_UNIT)))

    @property
    def s(self) -> float:
        """Metres per unit."""
        return METRES_PER_UNIT[self.name]

    def to_si(self, length: Any) -> np.ndarray:
        """Lengths (any shape) in this unit -> metres."""
        return np.asarray(length, dtype=float) * self.s

    def from_si(self, length: Any) -> np.ndarray:
        """Lengths (any shape) in metres -> this unit."""
        return np.asarray(length, dtype=float) / self.s

    def params_to_si(self, params: fc.SimulationParams) -> fc.SimulationParams:
        """Gains in this unit -> SI (the same object in metres). The obstacle is converted separately."""
        if self.s == 1.0:
            return params
        return params.replace(**self._scaled(params, 1.0 / self.s))

    def changes_from_si(self, params: fc.SimulationParams, changes: dict[str, Any]) -> dict[str, Any]:
        """Field changes given in SI (from a command) -> this unit, for ``params.replace``."""
        if self.s == 1.0:
            return changes
        out = dict(changes)
        target = params.replace(**{k: v for k, v in changes.items() if k == "task"})
        for name, factor in _factors(self.s, length_rows(target)).items():
            if name in out:
                out[name] = _times(out[name], factor)
        return out

    def _scaled(self, params: fc.SimulationParams, s: float) -> dict[str, Any]:
        factors = _factors(s, length_rows(params))
        return {name: _times(getattr(params, name), factor) for name, factor in factors.items()}


METRES = Units("m")
"""The unit of everything the view shows."""


def _factors(s: float, rows: int) -> dict[str, float]:
    """Factor per field for lengths multiplied by ``1/s`` (SI -> a unit of ``s`` metres)."""
    return {"gamma": s**2, "transpose_alpha": s**2, "dls_delta": 1.0 / s**2, "dls_w0": 1.0 / s**rows}


def _times(value: Any, factor: float) -> Any:
    """``value * factor`` for numbers and matrices; anything else is passed on for validation to reject."""
    try:
        return np.asarray(value, dtype=float) * factor if np.ndim(value) else float(value) * factor
    except (TypeError, ValueError):
        return value
