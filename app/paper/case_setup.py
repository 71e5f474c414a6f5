"""The records of a case study: the setup of one run (:class:`CaseSetup`), its workspace (:class:`Reach`)
and the runs the reproduction compares (:class:`RunSpec`).

Pure data on ``fi_core`` (no robots, viser or matplotlib); :mod:`app.paper.cases` builds them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

import fi_core as fc


# ---------------------------------------------------------------------------------------------- records
@dataclass(frozen=True)
class Reach:
    """The reachable set of a point of the arm: a spherical shell about the shoulder.

    Used to tell when a reference lies outside the workspace (Case II) or when a pose cannot be achieved
    (Case III: the wrist centre that the desired pose implies must lie in the shell).
    """

    center: np.ndarray
    """(3,) shoulder centre (intersection of the first two joint axes), setup units."""
    inner: float
    """Inner radius |l2 - l1|, setup units."""
    outer: float
    """Outer radius l1 + l2, setup units."""
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """(3,) controlled point relative to the wrist centre, in the end-effector frame (0: the wrist itself)."""

    def wrist_target(self, sample: fc.ReferenceSample) -> np.ndarray:
        """(3,) where the wrist centre must be for the desired pose ``sample``."""
        R = fc.quaternion.as_matrix(sample.quat)
        return sample.position - R @ self.offset

    def margin(self, sample: fc.ReferenceSample) -> float:
        """Signed distance inside the shell (> 0 reachable, < 0 outside), setup units."""
        r = float(np.linalg.norm(self.wrist_target(sample) - self.center))
        return min(self.outer - r, r - self.inner)

    def reachable(self, sample: fc.ReferenceSample) -> bool:
        return self.margin(sample) >= 0.0

    def margins(self, positions: np.ndarray, quats: np.ndarray) -> np.ndarray:
        """:meth:`margin` of many desired poses at once: positions (T, 3), quats (T, 4) -> (T,)."""
        R = fc.quaternion.as_matrix(quats)  # (T, 3, 3)
        r = np.linalg.norm(positions - R @ self.offset - self.center, axis=-1)
        return np.minimum(self.outer - r, r - self.inner)


@dataclass(frozen=True)
class RunSpec:
    """One run of a case in the reproduction (one curve in its figures)."""

    label: str
    """Legend text, e.g. "FI, Γ = 25 I"."""
    method: str
    """One of ``fi_core.METHODS``."""
    overrides: tuple[tuple[str, Any], ...] = ()
    """``build`` overrides, in the case's paper units (e.g. ``(("gamma", 25.0),)``)."""

    @property
    def key(self) -> str:
        """File-name friendly identifier, e.g. "fi_gamma25"."""
        parts = [self.method] + [f"{k.replace('_', '')}{_fmt(v)}" for k, v in self.overrides]
        return "_".join(parts)


@dataclass(frozen=True)
class CaseSetup:
    """Everything needed to run one case with one method: pure data plus :meth:`simulation`."""

    name: str
    """"case1" .. "case4"."""
    title: str
    """Human title, e.g. "Case I - internal singularities"."""
    robot: str
    """Bundled robot name for ``robots.load``."""
    chain: fc.Chain
    """The kinematic chain in ``units`` (the bundled model scaled for cm)."""
    q0: np.ndarray
    """(n,) initial configuration, rad."""
    joint_mask: tuple[bool, ...] | None
    """Per joint, True if actuated in this case (Case I/II lock the last three)."""
    params: fc.SimulationParams
    """Gains and method, in ``units`` (Gamma in 1/(s unit^2), delta in unit^2, w0 in unit^3)."""
    reference: fc.Reference
    """The desired trajectory, anything with ``sample(t)``; lengths in ``units``."""
    duration: float
    """Simulated time, s."""
    dt: float
    """Integration step, s."""
    obstacle: fc.Obstacle | None
    """The obstacle objective (Case IV), also in ``params.obstacle``."""
    control_points: str
    """Where the obstacle objective is evaluated: a ``fi_core.CONTROL_POINT_MODES`` mode."""
    units: str
    """"cm" or "m": the length unit of chain, reference, gains and every reported error."""
    notes: tuple[str, ...]
    """What was chosen where the paper is silent, and caveats of the chosen units."""
    ee_link: str
    """Link carrying the controlled point."""
    ee_point: np.ndarray
    """(3,) controlled point in ``ee_link``'s frame, ``units`` (the wrist centre in Cases I-II)."""
    plane: tuple[int, int]
    """World axes of the plane the paper plots the trajectory in, e.g. (0, 2)."""
    reach: Reach | None = None
    """The workspace shell of the controlled point (Cases I-III), or None."""
    task_note: str = ""
    """Short description of the reference for plots and logs."""

    def simulation(self) -> fc.Simulation:
        """A fresh closed loop at t = 0, q = q0, Theta = 0."""
        cp = None
        ee_index = self.chain.link_index(self.ee_link)
        if self.obstacle is not None:
            cp = fc.make_control_points(self.chain, self.control_points, ee_index, self.ee_point)
        return fc.Simulation(
            self.chain,
            self.params,
            self.reference,
            self.q0,
            ee_link=ee_index,
            ee_point=self.ee_point,
            control_points=cp,
        )

    @property
    def n_steps(self) -> int:
        return round(self.duration / self.dt)


def _fmt(value: Any) -> str:
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value).replace(".", "p")
