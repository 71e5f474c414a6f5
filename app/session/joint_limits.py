"""The joint-limit mode of the demo: off, the limit objective (one more row of K_+, eqs. 23-25), or the
objective plus the hard velocity clamp, for every arm and method (``fi_core.joint_limits``).

A :class:`JointLimitSettings` is a frozen value; the session turns it into the two ``SimulationParams``
fields for its current chain (:meth:`JointLimitSettings.fields`) every time it installs parameters, so the
limits always belong to the robot shown. Off by default, and switched off when a paper case starts (the
cases run as the paper has them). Joints without finite limits (URDF "continuous") contribute nothing.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

import fi_core as fc

MARGIN = 0.1
"""Activation distance d of the objective, rad (m for a prismatic joint), or a quarter of a joint's range
if that is smaller: f_l is exactly 0 (and the row K_l zero) farther than d from every limit."""
GAIN_RANGE = (1e-2, 1e2)
"""Accepted objective gains alpha_l (the Joint limits slider spans it on a log scale)."""


@dataclass(frozen=True)
class JointLimitSettings:
    """What the Joint limits folder sets."""

    enabled: bool = False
    """Respect the joint limits: the objective row is added to K_+ (every method)."""
    clamp: bool = False
    """With ``enabled``, also clip every joint velocity that would cross a limit within the step."""
    gain: float = 1.0
    """Objective gain alpha_l, in ``GAIN_RANGE``."""

    def __post_init__(self) -> None:
        for name in ("enabled", "clamp"):
            value = getattr(self, name)
            if not isinstance(value, (bool, np.bool_)):
                raise fc.InvalidParameterError(f"joint limits {name}", value, "True or False")
            object.__setattr__(self, name, bool(value))
        low, high = GAIN_RANGE
        number = isinstance(self.gain, (int, float, np.integer, np.floating)) and not isinstance(self.gain, bool)
        gain = float(self.gain) if number else math.nan  # a browser's "2" is not a number
        if not math.isfinite(gain) or not low <= gain <= high:
            raise fc.InvalidParameterError("joint limit gain", self.gain, f"a finite number in [{low:g}, {high:g}]")
        object.__setattr__(self, "gain", gain)

    def replace(self, **changes) -> JointLimitSettings:
        return dataclasses.replace(self, **changes)

    def fields(self, chain: fc.Chain) -> dict[str, object]:
        """``joint_limits`` and ``joint_limit_clamp`` for ``SimulationParams.replace`` on this chain."""
        if not self.enabled:
            return {"joint_limits": None, "joint_limit_clamp": False}
        return {"joint_limits": limits_of(chain, self.gain), "joint_limit_clamp": self.clamp}


def limits_of(chain: fc.Chain, gain: float) -> fc.JointLimits:
    """The chain's URDF limits with the margin ``MARGIN`` (a quarter of the range where that is smaller)."""
    span = chain.upper - chain.lower  # inf for a joint without limits
    margin = np.where(np.isfinite(span), np.minimum(MARGIN, span / 4.0), MARGIN)
    return fc.JointLimits.from_chain(chain, margin=margin, gain=gain)


def min_margin(lower: np.ndarray, upper: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(...) smallest signed distance of a joint to its nearest limit, rad (negative past it; inf if none).

    Args:
        lower, upper: (n,) the limits (``-inf``/``inf`` where there is none).
        q: (..., n) joint positions.
    """
    return np.min(np.minimum(q - lower, upper - q), axis=-1, initial=np.inf)


@dataclass(frozen=True, eq=False)
class JointLimitFrame:
    """The joint-limit mode and margins as a frame shows them (SI: rad, or m for a prismatic joint)."""

    enabled: bool
    clamp: bool
    gain: float
    lower: np.ndarray
    """(n,) lower limits of the robot shown (``-inf`` where there is none)."""
    upper: np.ndarray
    margins: dict[str, float]
    """Per running arm, the smallest distance of a joint to its limit now (negative past it; inf if none)."""

    @classmethod
    def of(cls, settings: JointLimitSettings, chain: fc.Chain, q_by_arm: dict[str, np.ndarray]) -> JointLimitFrame:
        margins = {name: float(min_margin(chain.lower, chain.upper, q)) for name, q in q_by_arm.items()}
        return cls(settings.enabled, settings.clamp, settings.gain, chain.lower, chain.upper, margins)
