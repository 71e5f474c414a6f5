"""Per-method ellipsoids: the "Ellipsoids" folder (toggles and readout) and the ellipsoids in the 3D view.

For every displayed arm, in its colour, at its controlled point: a wireframe ellipsoid, the kinematic one
of its task rows (``{K u : ‖u‖ ≤ 1}``, or its force dual), and a translucent solid one, what its method
produces from the unit ball of commands (``{K M v : ‖v‖ ≤ 1}``, :mod:`app.session.ellipsoid_watch`). At a
regular pose every method's solid ellipsoid is the unit sphere; near a singularity the kinematic one
flattens, pinv's stays a sphere (its joint gain 1/σ_min explodes), DLS's and the FI's flatten along the
weak direction. Both read nothing but frames.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import viser

import fi_core as fc
from app.session import teach_commands as tc
from app.session.ellipsoid_watch import PARTS, ArmEllipsoid, EllipsoidFrame
from app.session.frame import Frame
from app.view.bindings import Bindings
from fi_core.ellipsoid import KINDS

KINEMATIC_SCALE = {"velocity": 0.25, "force": 0.05}
"""Drawn kinematic semi-axis per unit: m per (m/rad) or per (rad/rad) for velocity (the displacement for a
0.25 rad joint move), m per (N/(N·m)) for force."""
METHOD_SCALE = 0.15
"""Drawn method semi-axis per unit of produced speed per commanded speed, as a fraction of the reach: the
unit sphere (exact tracking) has radius 0.15 x reach."""
MAX_SEMI = 1.0
"""Longest drawn semi-axis, as a fraction of the reach (the force ellipsoid is infinite at a singularity)."""
MIN_SEMI = 2e-3
"""Shortest drawn semi-axis, fraction of the reach (a flat ellipsoid stays drawable)."""
CLOSED_TEXT = "Tick it to draw, for every arm, what its method lets through beside the kinematic ellipsoid."


def _semi(values: np.ndarray, scale: float, reach: float) -> tuple[float, float, float]:
    return tuple(float(np.clip(v * scale, MIN_SEMI * reach, MAX_SEMI * reach)) for v in values)


def scale_text(kind: str, part: str, reach: float) -> str:
    """The drawing scale, said on screen (SI)."""
    unit = {"linear": "m/s", "angular": "rad/s"}[part]
    kin = "m/rad" if part == "linear" else "rad/rad"
    if kind == "velocity":
        return (
            f"Scale: wireframe = kinematic, semi-axis σ_i × {KINEMATIC_SCALE['velocity']} m per {kin} (a 0.25 rad "
            f"joint move); solid = produced {unit} per commanded {unit}, 1 ↦ {METHOD_SCALE * reach:.3g} m "
            f"(the sphere of exact tracking)."
        )
    return (
        f"Scale: force (dual) ellipsoids. Wireframe: semi-axis 1/σ_i × {KINEMATIC_SCALE['force']} m per "
        f"(N per N·m); solid: 1/(produced per commanded), 1 ↦ {METHOD_SCALE * reach:.3g} m; drawn at most "
        f"{MAX_SEMI * reach:.3g} m (infinite along a singular direction)."
    )


def _number(x: float) -> str:
    return "∞" if not math.isfinite(x) or x > 1e12 else f"{x:.3g}"


def readout(f: EllipsoidFrame, reach: float, w_unit: str) -> str:
    """One row per arm: σ_min, κ, w of its task Jacobian, what its method produces, its joint-speed gain."""
    rows = [
        f"| arm | σ_min | κ | w [{w_unit}] | produced min-max | joint gain |",
        "|---|---|---|---|---|---|",
    ]
    for name, e in f.arms.items():
        arm = "main" if name == "main" else f"{name} ghost"
        rows.append(
            f"| {arm}: {e.label} | {e.sigma_min:.3g} | {_number(e.kappa)} | {e.w:.3g} | "
            f"{e.produced[0]:.3f}-{e.produced[1]:.3f} | {e.joint_gain:.3g} |"
        )
    unit = "rad/s per m/s" if f.part == "linear" else "rad/s per rad/s"
    note = f"  \n_{f.note}._" if f.note else ""
    legend = (
        f"_σ_min, κ = σ_max/σ_min, w = sqrt(det(K Kᵀ)) of the task Jacobian (σ in m/rad on position rows); produced: "
        f"smallest and largest {f.part} speed per unit command; joint gain: largest joint speed per unit command "
        f"({unit})._"
    )
    return "\n".join(rows) + note + "\n\n" + legend + "  \n" + scale_text(f.kind, f.part, reach)


class EllipsoidPanel:
    """The Ellipsoids folder: on/off, velocity or force, linear or angular rows, and the per-arm table.

    Args:
        gui: ``server.gui``.
        bindings: The panel's bindings.
        frame: The first frame (its ``ellipsoid_view`` sets the widgets' initial values).
    """

    def __init__(self, gui: viser.GuiApi, bindings: Bindings, frame: Frame) -> None:
        on, kind, part = frame.ellipsoid_view
        with gui.add_folder("Ellipsoids", expand_by_default=False):
            self.gui_open = bindings.bind(
                gui.add_checkbox("Per-method ellipsoids", on, hint="what each arm's method lets through"),
                lambda value: tc.SetEllipsoids(open=value),
                lambda f: f.ellipsoid_view[0],
            )
            self.gui_kind = bindings.bind(
                gui.add_dropdown("Kind", KINDS, initial_value=kind, hint="velocity, or its dual: force"),
                lambda value: tc.SetEllipsoids(kind=value),
                lambda f: f.ellipsoid_view[1],
            )
            self.gui_part = bindings.bind(
                gui.add_dropdown("Rows", PARTS, initial_value=part, hint="angular: the pose task's orientation rows"),
                lambda value: tc.SetEllipsoids(part=value),
                lambda f: f.ellipsoid_view[2],
            )
            self.gui_readout = gui.add_markdown(CLOSED_TEXT)
        self._text = CLOSED_TEXT

    def refresh(self, frame: Frame) -> None:
        f = frame.ellipsoids
        if f is not None:
            text = readout(f, frame.robot.geometry.reach, frame.w_unit)
        elif frame.ellipsoid_view[0]:
            text = "Waiting for the next step (the simulation is paused?)."
        else:
            text = CLOSED_TEXT
        if text != self._text:
            self.gui_readout.content = text
            self._text = text


class MethodEllipsoids:
    """Two ellipsoids per arm in the 3D view (hidden while off).

    Args:
        server: The viser server.
        reach: The robot's reach, m (the drawing scale).
        colors: Arm name -> RGB.
    """

    def __init__(self, server: viser.ViserServer, reach: float, colors: dict[str, tuple[int, int, int]]) -> None:
        self.reach = float(reach)
        scene = server.scene
        self.kinematic: dict[str, Any] = {}
        self.method: dict[str, Any] = {}
        for name in ("main", "fi", "dls", "pinv"):
            color = colors[name]
            self.kinematic[name] = scene.add_icosphere(
                f"/ellipsoids/{name}/kinematic", radius=1.0, color=color, subdivisions=2, wireframe=True,
                opacity=0.6, cast_shadow=False, receive_shadow=False, visible=False,
            )  # fmt: skip
            self.method[name] = scene.add_icosphere(
                f"/ellipsoids/{name}/method", radius=1.0, color=color, subdivisions=3, opacity=0.35,
                cast_shadow=False, receive_shadow=False, visible=False,
            )  # fmt: skip
        self.shown: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {}
        """Arm name -> (kinematic semi-axes, method semi-axes) drawn, m."""
        self._drawn: EllipsoidFrame | None = None

    def remove(self) -> None:
        for handle in (*self.kinematic.values(), *self.method.values()):
            handle.remove()

    def render(self, f: EllipsoidFrame | None) -> None:
        """Draw the frame's ellipsoids (inside the scene's ``server.atomic()``), hide the others."""
        if f is self._drawn and (f is not None or not self.shown):  # 10 Hz data, 60 Hz frames: send once
            return
        self._drawn = f
        arms = {} if f is None else f.arms
        for name in self.kinematic:
            e = arms.get(name)
            if e is None:
                if name in self.shown:
                    self.kinematic[name].visible = self.method[name].visible = False
                    del self.shown[name]
                continue
            self.shown[name] = self._draw(name, e, f.kind)

    def _draw(self, name: str, e: ArmEllipsoid, kind: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
        kin = _semi(e.kinematic_semi, KINEMATIC_SCALE[kind], self.reach)
        met = _semi(e.method_semi, METHOD_SCALE * self.reach, self.reach)
        pairs = ((self.kinematic[name], kin, e.kinematic_axes), (self.method[name], met, e.method_axes))
        for handle, semi, axes in pairs:
            handle.position = e.center
            handle.wxyz = fc.quaternion.from_matrix(axes)
            handle.scale = semi
            handle.visible = True
        return kin, met
