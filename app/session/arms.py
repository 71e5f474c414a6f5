"""The displayed arms: the main arm and the ghosts, one ``fi_core.Simulation`` each, on one chain.

The main arm runs the method chosen in the panel; each ghost runs a comparison method with the same gains,
task, obstacle, joint locks and reference. Which methods the ghosts run, and which are enabled, is decided
here and only here (:data:`GHOST_METHODS`, :meth:`ArmSet.enable`, :attr:`ArmSet.running`), so that a change
of that policy is one edit. The policy: the ghosts are the *other* methods. A ghost whose method is the main
arm's is never run (it would be a duplicate of the main arm), so with pinv as the main method the FI and DLS
ghosts are shown, with FI the DLS and pinv ghosts. The FI ghost runs the composite law (eq. 18) with the
main arm's Γ and "Modified law".

A ghost enabled mid-run starts at the main arm's configuration, on its own clock (t = 0): its reference is
seen ``time_offset`` seconds later so that every arm chases the same target at the same instant.
"""

from __future__ import annotations

import numpy as np

import fi_core as fc
from app.trajectories import TimeShifted

GHOST_METHODS = ("fi", "dls", "pinv")
"""Methods that can drive a ghost arm (``SimulationParams.method``)."""
ARMS = ("main", *GHOST_METHODS)
"""Every arm's name, main first."""


def method_label(params: fc.SimulationParams) -> str:
    """Human-readable method, e.g. "FI composite (eq. 18)"."""
    if params.method == "fi":
        eq = {"composite": "18", "right": "14", "left": "16"}[params.law]
        return f"FI {params.law} (eq. {eq}){'' if params.modified else ', plain u = Theta v'}"
    return {"pinv": "pinv", "dls": "DLS", "transpose": "transpose"}[params.method]


class ArmStepError(fc.FiError, RuntimeError):
    """A step of one arm failed; the message names the arm, its method and the time."""


class ArmSet:
    """Every arm of one robot, stepped together.

    Args:
        chain: The chain in the session's length unit.
        q: (n,) initial configuration, rad.
        ee_index: Link carrying the controlled point.
        ee_point: (3,) controlled point in that link's frame, session unit.
        ghosts: The ghost methods enabled.
    """

    def __init__(
        self, chain: fc.Chain, q: np.ndarray, ee_index: int, ee_point: np.ndarray, ghosts: tuple[str, ...]
    ) -> None:
        for g in ghosts:
            if g not in GHOST_METHODS:
                raise fc.InvalidParameterError("ghost", g, "one of " + ", ".join(GHOST_METHODS))
        self.chain = chain
        self.ee_index = int(ee_index)
        self.ee_point = np.asarray(ee_point, dtype=float).copy()
        q = np.asarray(q, dtype=float)
        self.sims = {name: fc.Simulation(chain, q0=q, ee_link=self.ee_index, ee_point=self.ee_point) for name in ARMS}
        self.offsets = dict.fromkeys(ARMS, 0.0)
        """Per arm, main time minus its own time, s."""
        self.enabled = {g: g in ghosts for g in GHOST_METHODS}
        """The ghosts the user asked for (a ghost of the main arm's own method is not run even if enabled)."""
        self._reference: fc.Reference = self.sims["main"].reference

    @property
    def main(self) -> fc.Simulation:
        return self.sims["main"]

    @property
    def running(self) -> tuple[str, ...]:
        """The arms stepped and shown: "main" and the ghosts shown (:attr:`ghosts`)."""
        return ("main", *self.ghosts)

    @property
    def ghosts(self) -> tuple[str, ...]:
        """The ghosts shown: enabled, and of another method than the main arm's (never a duplicate)."""
        main = self.main.params.method
        return tuple(g for g in GHOST_METHODS if self.enabled[g] and g != main)

    @property
    def enabled_ghosts(self) -> tuple[str, ...]:
        """The ghosts enabled (the panel's checkboxes), shown or not."""
        return tuple(g for g in GHOST_METHODS if self.enabled[g])

    def set_params(self, params: fc.SimulationParams, control_points: fc.ControlPoints) -> tuple[str, ...]:
        """Install parameters on every arm (ghosts with their own method). The main arm validates first:
        if it refuses (e.g. a joint mask of the wrong length) nothing has changed.

        Returns the ghosts that appeared because the main arm changed method (they start from the main arm's
        configuration now, like a ghost enabled mid-run).
        """
        before = self.ghosts
        for name in ARMS:
            self.sims[name].set_params(params if name == "main" else _ghost_params(params, name))
            self.sims[name].set_control_points(control_points)
        appeared = tuple(g for g in self.ghosts if g not in before)
        for g in appeared:
            self._start_ghost(g)
        return appeared

    def set_reference(self, reference: fc.Reference) -> None:
        self._reference = reference
        for name, sim in self.sims.items():
            offset = self.offsets[name]
            sim.set_reference(reference if offset == 0.0 else TimeShifted(reference, offset))

    def step(self, dt: float) -> dict[str, fc.Snapshot]:
        """One step of every running arm.

        Raises:
            ArmStepError: a step failed (the message says which arm, which method, when and why).
        """
        out = {}
        for name in self.running:
            sim = self.sims[name]
            try:
                out[name] = sim.step(dt)
            except Exception as exc:
                where = "main arm" if name == "main" else f"{name} ghost"
                raise ArmStepError(f"{where} ({method_label(sim.params)}) failed at t = {sim.t:.3f} s: {exc}") from exc
        return out

    def reset(self, q: np.ndarray) -> None:
        """Every arm back to t = 0 at q, Theta = 0."""
        for name, sim in self.sims.items():
            sim.reset(q)
            self.offsets[name] = 0.0
        self.set_reference(self._reference)

    def teleport(self, q: np.ndarray) -> None:
        """Every arm to q now (time goes on), Theta = 0."""
        for sim in self.sims.values():
            sim.set_q(q)
            sim.reset_theta()

    def reset_theta(self) -> None:
        for sim in self.sims.values():
            sim.reset_theta()

    def enable(self, method: str, enabled: bool) -> bool:
        """Show (and simulate) or hide a ghost; returns True if that changed anything.

        Raises:
            InvalidParameterError: not a ghost method.
        """
        if method not in GHOST_METHODS:
            raise fc.InvalidParameterError("ghost", method, "one of " + ", ".join(GHOST_METHODS))
        enabled = bool(enabled)
        if self.enabled[method] == enabled:
            return False
        self.enabled[method] = enabled
        if enabled:
            self._start_ghost(method)
        return True

    def _start_ghost(self, method: str) -> None:
        """A ghost starts from where the main arm is now, on the same clock."""
        ghost = self.sims[method]
        ghost.reset(self.main.q)
        self.offsets[method] = self.main.t - ghost.t
        self.set_reference(self._reference)


def _ghost_params(params: fc.SimulationParams, method: str) -> fc.SimulationParams:
    """A ghost's parameters: the main arm's with the ghost's method (the FI ghost on the composite law)."""
    if method == "fi":
        return params.replace(method="fi", law="composite" if params.method != "fi" else params.law)
    return params.replace(method=method)
