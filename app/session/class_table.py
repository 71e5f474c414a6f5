"""The teacher's class table (``fi-demo --classroom``): one row per student seat, from its latest frame.

No viser: :func:`rows` reads the seats' runners' frames (immutable), :func:`markdown` writes the table the
teacher's panel shows (``app.view.teacher_panel``), refreshed once a second by ``app.classroom``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from app.session.arms import method_label
from app.session.seats import Seat


@dataclass(frozen=True)
class ClassRow:
    """One student, as their session stands."""

    student: int
    """The seat's number ("student N")."""
    name: str
    """The name the student typed, else "student N" (``Seat.label``: letters, digits, spaces and . - ')."""
    connected: bool
    """The browser is there now (else the seat waits for it)."""
    robot: str
    method: str
    """The main arm's method label, e.g. "FI composite (eq. 18)"."""
    gamma: float | None
    """The FI gain Γ, 1/(s·m²) (None for a matrix Γ)."""
    error_position: float | None
    """The main arm's ‖e_p‖, m (None before its first recorded step)."""
    sigma_min: float | None
    """The smallest singular value of its task Jacobian (None before its first recorded step)."""
    singular: bool
    """The arm is in the singular neighbourhood (w < w0: the status line's warning)."""


def rows(seats: Iterable[Seat]) -> list[ClassRow]:
    """The students' rows (teacher seats left out), by seat number."""
    out = []
    for seat in seats:
        runner = seat.runner
        if seat.teacher or runner is None:
            continue
        frame = runner.frame
        main = frame.arms["main"]
        d = main.diagnostics
        gamma = frame.params.gamma
        out.append(
            ClassRow(
                student=seat.number,
                name=seat.label,
                connected=seat.client_id is not None,
                robot=frame.robot.name,
                method=method_label(frame.params),
                gamma=float(gamma) if isinstance(gamma, (int, float)) else None,
                error_position=None if d is None else float(d.error_position),
                sigma_min=None if d is None else float(d.sigma_min),
                singular=frame.warning is not None,
            )
        )
    return sorted(out, key=lambda r: r.student)


def _number(value: float | None, unit: str = "") -> str:
    if value is None or not math.isfinite(value):
        return "–"
    return f"{value:.3g}{unit}"


def markdown(table: list[ClassRow]) -> str:
    """The class table as markdown (a line saying so when no student has a seat yet)."""
    if not table:
        return "_No student has a seat yet: they open the demo's address (without the teacher part)._"
    lines = [
        "| # | student | robot | method | Γ | ‖e_p‖ | σ_min | |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in table:
        flag = "**singular**" if r.singular else ""
        away = "" if r.connected else " (away)"
        lines.append(
            f"| {r.student} | {r.name}{away} | {r.robot} | {r.method} | {_number(r.gamma)} | "
            f"{_number(r.error_position, ' m')} | {_number(r.sigma_min)} | {flag} |"
        )
    return "\n".join(lines)
