"""The gains of :func:`fi_core.solve_ik`: Newton-like defaults, not the demo's real-time ones.

An IK iteration is one closed-loop step of nominal length ``dt`` on a static target: ``Δq = dt u`` with
``u = Θ Θᵀ Kᵀ v`` (eq. 21), ``v = Λ e`` (eq. 11) and Θ advanced exactly over dt (eq. 18,
``fi_core.exact_step``). The defaults make each iteration a Newton step where the arm is well conditioned:

* ``Λ dt = 1``: the command asks for the whole error in one step (the orientation error is the rotation
  vector, angle times axis, so that the step is exact to first order at any angle);
* ``γ dt = 1e4 m⁻²``: every direction with ``σ² γ dt ≫ 1`` relaxes to 1/σ within the step
  (``e^{-2 γ dt σ²}`` of it is left), so Θ lands on K⁺ in one exact step away from singularities, while the
  directions with σ below ``1 / sqrt(2 γ dt) ≈ 7 mm/rad`` are filtered (their gain stays bounded);
* ``max_step = 1 rad``: the largest joint step of one iteration (the step is scaled down as a whole), which
  keeps a far start from overshooting.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from fi_core.exceptions import InvalidParameterError
from fi_core.filtered_inverse import GAMMA_MAX
from fi_core.validation import check_scalar


@dataclass(frozen=True)
class IKGains:
    """Gains of one IK solve (module docstring); validated when built."""

    dt: float = 1e-3
    """Nominal length of one iteration, s (only the products with it matter)."""
    lambda_p: float = 1e3
    """Position gain Λ_p, 1/s (``Λ_p dt = 1``: the whole position error per step)."""
    lambda_o: float = 1e3
    """Orientation gain Λ_o on the rotation vector, 1/s."""
    gamma: float = 1e7
    """FI update gain γ, 1/(s m²) (``γ dt = 1e4 m⁻²``)."""
    max_step: float = 1.0
    """Largest joint step of one iteration, rad or m."""
    dls_delta: float = 1e-4
    """DLS (``method="dls"``) maximum damping λ², m² (:func:`fi_core.dls_control`)."""
    dls_w0: float = 1e-3
    """DLS manipulability threshold, units of ``sqrt(det(K Kᵀ))``."""

    def __post_init__(self) -> None:
        for name, high in (("dt", 1e3), ("lambda_p", 1e12), ("lambda_o", 1e12), ("gamma", GAMMA_MAX)):
            object.__setattr__(
                self, name, check_scalar(name, getattr(self, name), low=0.0, high=high, low_inclusive=False)
            )
        object.__setattr__(self, "max_step", check_scalar("max_step", self.max_step, low=0.0, low_inclusive=False))
        for name in ("dls_delta", "dls_w0"):
            object.__setattr__(self, name, check_scalar(name, getattr(self, name), low=0.0, high=1e12))

    @classmethod
    def from_keywords(cls, gains: dict) -> IKGains:
        """An :class:`IKGains` from keyword arguments, naming the valid ones when a name is unknown."""
        names = [f.name for f in dataclasses.fields(cls)]
        for key in gains:
            if key not in names:
                raise InvalidParameterError("gain", key, "one of " + ", ".join(repr(n) for n in names))
        return cls(**gains)
