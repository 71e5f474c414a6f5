"""The Solver folder: method, Γ (log slider + value box), modified law, Reset Θ, DLS δ and w0, ghosts."""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING

import numpy as np

from app.session.frame import Frame
from app.view import handlers as h
from app.view.log_control import LogControl

if TYPE_CHECKING:
    from app.view.panel import Panel

GAMMA_EXPONENT_RANGE = (0.0, 10.0)
"""Gamma slider: 10^0 .. 10^10 1/(s m^2) (the paper's cm gains are 1e4 and 2.5e5 in SI)."""
W0_EXPONENT_RANGE = (-6.0, 0.0)
"""DLS w0 slider: 10^-6 .. 1 (m³ or m²; Case IV uses 0.5 m²)."""
GHOSTS = (("fi", "Ghost: FI (teal)"), ("dls", "Ghost: DLS (orange)"), ("pinv", "Ghost: pinv (red)"))
"""Ghost checkboxes: method, label (colour of the ghost and of its plot series)."""


def scalar_gamma(frame: Frame) -> float | None:
    """Γ in force if it is a scalar (a case may set a matrix), 1/(s·m²)."""
    g = frame.params.gamma
    return float(g) if np.ndim(g) == 0 else None


def _ghost_hint(method: str, frame: Frame) -> str:
    if frame.params.method == method:
        return "the main arm runs this method: its ghost would be a duplicate, so it is not shown"
    return "show (and simulate) this method beside the main arm, from the same target"


def solver_folder(p: Panel, frame: Frame) -> None:
    gui, bind = p.server.gui, p.bindings
    prm = frame.params
    with gui.add_folder("Solver"):
        method = h.method_choice(prm.method, prm.law)
        p.gui_method = bind.bind(
            gui.add_dropdown("Method", tuple(h.METHOD_CHOICES), initial_value=method,
                             hint="the main arm's method; the other methods are the ghosts"),
            h.method,
            lambda f: h.method_choice(f.params.method, f.params.law),
        )  # fmt: skip
        p.gamma = LogControl(
            gui, bind, "Γ [1/(s·m²)]", GAMMA_EXPONENT_RANGE, scalar_gamma(frame) or 1e4,
            h.gamma, scalar_gamma,
            "FI update gain Γ, 1/(s·m²): the slider is logarithmic, the box takes the value itself",
        )  # fmt: skip
        p.gui_gamma, p.gui_gamma_box = p.gamma.gui_slider, p.gamma.gui_box
        p.gui_modified = bind.bind(
            gui.add_checkbox("Modified law u = ΘΘᵀKᵀv (eq. 21)", bool(prm.modified),
                             hint="FI only: u = ΘΘᵀKᵀv (eq. 21) when ticked, the plain u = Θv otherwise"),
            h.modified, lambda f: bool(f.params.modified),
        )  # fmt: skip
        p.gui_reset_theta = bind.bind_button(gui.add_button("Reset Θ", hint="FI only: Θ = 0"), h.reset_theta)
        p.gui_dls_delta = bind.bind(
            gui.add_slider("DLS δ [m²]", 0.0, 0.3, 0.001, float(prm.dls_delta), hint="DLS maximum damping λ², m²"),
            h.dls_delta, lambda f: f.params.dls_delta,
        )  # fmt: skip
        p.dls_w0 = LogControl(
            gui, bind, f"DLS w0 [{frame.w_unit}]", W0_EXPONENT_RANGE, float(prm.dls_w0),
            h.dls_w0, lambda f: float(f.params.dls_w0), w0_hint(frame),
        )  # fmt: skip
        p.gui_dls_w0, p.gui_dls_w0_box = p.dls_w0.gui_slider, p.dls_w0.gui_box
        p.gui_ghosts = {}
        for method_name, label in GHOSTS:
            p.gui_ghosts[method_name] = bind.bind(
                gui.add_checkbox(label, method_name in frame.ghost_choices, hint=_ghost_hint(method_name, frame)),
                functools.partial(h.ghost, method_name),
                functools.partial(lambda m, f: m in f.ghost_choices, method_name),
            )
        p.gui_ghost_fi, p.gui_ghost_dls, p.gui_ghost_pinv = (p.gui_ghosts[m] for m, _ in GHOSTS)


def w0_hint(frame: Frame) -> str:
    return (
        f"DLS damps when the manipulability w = sqrt(det(K Kᵀ)) < w0 ({frame.w_unit}); the same w0 sets the "
        "near-singular warning and the line on the w plot (σ_min has its own plot)"
    )


def refresh_solver(p: Panel, frame: Frame) -> None:
    """Labels, hints and the ghost checkboxes' state for a frame."""
    p.dls_w0.set_label(f"DLS w0 [{frame.w_unit}]")
    p.dls_w0.hint = w0_hint(frame)
    p.dls_w0.set_disabled(False, None)  # w0 always applies (the DLS arms, the warning, the w plot's line)
    for method_name, box in p.gui_ghosts.items():
        duplicate = frame.params.method == method_name
        hint = _ghost_hint(method_name, frame)
        if box.disabled != duplicate:
            box.disabled = duplicate
        if box.hint != hint:
            box.hint = hint
