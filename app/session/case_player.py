"""The paper's case studies in the demo: which units each runs in, what to watch, where it starts, when it loops.

A case's setup comes from :mod:`app.paper.cases` (the same data the headless reproduction runs). Case III
runs on the Zebra Zero scaled to centimetres, the paper's units: the trade-off between position and
orientation depends on the length unit (the orientation rows are unitless), and in metres the orientation
always wins (``docs/reproduction.md``). The view still shows it in metres. The other cases are exact in
metres.
"""

from __future__ import annotations

from typing import Any

CASE_UNITS = {"case1": "m", "case2": "m", "case3": "cm", "case4": "m"}
"""The length unit the demo runs each case in (the view always shows metres)."""

WATCH = {
    "case1": "Watch the commanded ‖q̇‖ plot: pinv's speed explodes as the wrist centre nears the singular "
    "neighbourhood while FI's stays bounded with a small error; DLS trades error for speed. **Why pinv has "
    "the largest error here** while the paper's Fig. 4 shows it with the smallest (0.04 cm): the paper's pinv "
    "is uncapped and reaches 45 rad/s; here every arm is capped by the joint speed limit (the dashed line on "
    "the speed plot, Simulation → Joint speed limit), so pinv is slowed down and falls behind. Raise the "
    "limit to 50 rad/s and pinv tracks as in the paper.",
    "case2": "The circle leaves the workspace: FI stays bounded outside it and recovers on re-entry. Set Γ "
    "to 2.5e5 (the paper's 25 I) or 1e4 (I): the larger gain deviates less at the transition points.",
    "case3": "The desired pose is unreachable on the far side of the circle: with Λp = 100, Λo = 10 the "
    "position wins (‖e_p‖ small, ‖e_o‖ grows); swap them (Λp = 10, Λo = 100) and the orientation wins. "
    "Runs in centimetres, the paper's units (shown in metres; Γ, δ and w0 shown in SI).",
    "case4": "The obstacle (purple) pushes the arm off the straight path: the closest approach grows with "
    "α_f (try 0, 0.5, 1, 2 in the Obstacle folder); α_f = 0 is plain tracking.",
}
"""What to look at in each case, shown in the panel under the paper's claim."""


def _cases() -> Any:
    # Imported on first use: app.paper.cases loads robots (yourdfpy, trimesh: seconds), which importing the
    # session layer does not need (a robot is loaded in the background, app.session.loader).
    from app.paper import cases

    return cases


def titles() -> dict[str, str]:
    """Case name -> title, e.g. ``{"case1": "Case I - internal singularities", ...}``."""
    return {name: spec.title for name, spec in _cases().CASES.items()}


def describe(name: str) -> str:
    """Markdown: the case's title, what the paper claims and what to watch."""
    spec = _cases().CASES[name]
    return f"**{spec.title}.** The paper: {spec.claim}  \n{WATCH[name]}"


def build(name: str) -> Any:
    """The case's ``CaseSetup`` in the units the demo runs it in (:data:`CASE_UNITS`).

    Raises:
        InvalidParameterError: unknown case (lists the valid ones).
    """
    return _cases().build(name, units=CASE_UNITS.get(name, "m"))


class CasePlayer:
    """The case being played (or none): its setup, its start, its loop."""

    def __init__(self) -> None:
        self.setup: Any | None = None

    @property
    def name(self) -> str | None:
        return None if self.setup is None else self.setup.name

    @property
    def text(self) -> str | None:
        """What the panel shows about the case being played."""
        return None if self.setup is None else describe(self.setup.name)

    def start(self, setup: Any) -> None:
        self.setup = setup

    def stop(self) -> None:
        self.setup = None

    def finished(self, t: float) -> bool:
        """True when the case has run its duration (it then loops)."""
        return self.setup is not None and t >= float(self.setup.duration)
